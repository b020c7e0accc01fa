"""The host layer's seams: one for every place a fusion can declare that the model takes the force."""

import torch

from force_adapter.fusions import FUSIONS, MODEL_ENTRIES
from force_adapter_lerobot.seams import SEAMS, Seam, with_token


def test_every_place_the_model_takes_the_force_has_its_seam():
    assert tuple(SEAMS) == MODEL_ENTRIES
    assert all(FUSIONS[name].enters in SEAMS for name in FUSIONS if FUSIONS[name].model_reads_force)
    assert all(isinstance(seam, Seam) for seam in SEAMS.values())


def test_a_token_opens_its_own_block_at_the_start_and_joins_the_last_block_at_the_end():
    embs, token = torch.zeros(2, 3, 4), torch.ones(2, 1, 4)
    pad, att = torch.tensor([[1, 1, 0], [1, 1, 1]]).bool(), torch.tensor([[0, 0, 1], [0, 0, 1]])
    first = with_token(embs, pad, att, token, at_start=True)
    last = with_token(embs, pad, att, token, at_start=False)
    assert torch.equal(first[0][:, 0], token[:, 0]) and first[2][:, 0].tolist() == [1, 1] and first[1][:, 0].all()
    assert torch.equal(last[0][:, -1], token[:, 0]) and last[2][:, -1].tolist() == [0, 0] and last[1][:, -1].all()
