import pytest
import torch

from force_adapter.force_input import get_force

CPU = torch.device("cpu")


def test_returns_a_valid_force_unchanged():
    force = torch.randn(3, 6)
    assert get_force({"f": force}, "f", 6, 3, CPU) is force


@pytest.mark.parametrize(
    ("value", "error", "message"),
    [
        (torch.randn(3, 5), ValueError, r"batch\['f'\] must have shape \[3, 6\], got \[3, 5\]"),
        (torch.randn(3, 1, 6), ValueError, r"must have shape \[3, 6\], got \[3, 1, 6\]"),
        (torch.randn(2, 6), ValueError, r"must have shape \[3, 6\], got \[2, 6\]"),
        (torch.ones(3, 6, dtype=torch.int64), TypeError, r"must be a floating-point tensor, got dtype torch.int64"),
        ([[0.0] * 6] * 3, TypeError, r"must be a torch.Tensor of shape \[B, 6\], got list"),
        (torch.randn(3, 6, device="meta"), ValueError, r"batch\['f'\] is on meta, but the policy is on cpu"),
    ],
)
def test_rejects_bad_force_tensors(value, error, message):
    with pytest.raises(error, match=message):
        get_force({"f": value}, "f", 6, 3, CPU)


def test_rejects_non_finite_values_and_names_the_samples():
    force = torch.zeros(4, 6)
    force[1, 2] = float("nan")
    force[3, 0] = float("inf")
    with pytest.raises(ValueError, match=r"non-finite values \(NaN or inf\) in samples \[1, 3\]"):
        get_force({"f": force}, "f", 6, 4, CPU)


def test_missing_key_lists_the_keys_present():
    with pytest.raises(KeyError, match=r"no force key 'f'; it has keys \['action', 'observation.state'\]"):
        get_force({"observation.state": 0, "action": 0}, "f", 6, 3, CPU)
