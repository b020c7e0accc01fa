"""SparseMoE under two-process DistributedDataParallel (gloo, CPU) with idle experts on each rank."""

import torch
import torch.distributed as dist
import torch.multiprocessing as mp
from torch.nn.parallel import DistributedDataParallel

from force_adapter import SparseMoE

DIM, EXPERTS = 8, 4


def make_moe() -> SparseMoE:
    torch.manual_seed(0)
    moe = SparseMoE(DIM, DIM, EXPERTS)
    with torch.no_grad():
        moe.router.weight.zero_()
    return moe


def rank_input(rank: int) -> torch.Tensor:
    """Tokens that all pick expert ``rank`` once the router looks at feature ``rank`` only."""
    x = torch.zeros(6, DIM)
    x[:, rank] = 1.0 + torch.arange(6.0) / 6
    return x


def local_gradients(rank: int) -> dict[str, torch.Tensor]:
    moe = make_moe()
    with torch.no_grad():
        moe.router.weight.copy_(torch.eye(EXPERTS, DIM))
    moe(rank_input(rank)).output.sum().backward()
    return {n: p.grad.clone() for n, p in moe.named_parameters()}


def worker(rank: int, folder: str) -> None:
    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"file://{folder}/init", rank=rank, world_size=2)
    moe = make_moe()
    with torch.no_grad():
        moe.router.weight.copy_(torch.eye(EXPERTS, DIM))
    ddp = DistributedDataParallel(moe, find_unused_parameters=False)
    for _ in range(2):  # DDP raises at the second step if a parameter got no gradient in the first
        ddp.zero_grad()
        out = ddp(rank_input(rank))
        assert out.stats.tokens_per_expert.tolist() == [6 if e == rank else 0 for e in range(EXPERTS)]
        out.output.sum().backward()
    torch.save({n: p.grad.clone() for n, p in moe.named_parameters()}, f"{folder}/grads_{rank}.pt")
    # The reducer goes first, while the group is still registered, so that the group's last reference
    # is not dropped inside the reducer's destructor (a deadlock: see tests/helpers/ddp_train.py).
    del ddp
    dist.destroy_process_group()


def test_ddp_without_find_unused_parameters_averages_gradients_of_idle_experts(tmp_path):
    mp.spawn(worker, args=(str(tmp_path),), nprocs=2, join=True)  # spawned: no fork of this (threaded) process
    results = [torch.load(tmp_path / f"grads_{rank}.pt") for rank in range(2)]
    expected = {n: (local_gradients(0)[n] + local_gradients(1)[n]) / 2 for n in results[0]}
    for name, grad in expected.items():
        torch.testing.assert_close(results[0][name], grad, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(results[1][name], grad, rtol=1e-5, atol=1e-6)
    assert results[0]["experts.0.fc2.weight"].abs().sum() > 0 and results[0]["experts.1.fc2.weight"].abs().sum() > 0
    assert results[0]["experts.2.fc2.weight"].abs().sum() == 0  # idle on both ranks: a zero gradient, no error
