"""Fixtures: a tiny BS-RSCD tree and a tiny training config (see jcd_fixtures.py)."""

import pytest
import torch

from jcd_fixtures import TINY_CONFIG, make_bsrscd

# tiny tensors: one thread is as fast as two, and pytest-xdist runs two test processes
torch.set_num_threads(1)


@pytest.fixture
def bsrscd(tmp_path):
    return make_bsrscd(tmp_path / "bsrscd")


@pytest.fixture
def tiny_config(tmp_path, bsrscd):
    p = tmp_path / "tiny.toml"
    p.write_text(TINY_CONFIG.format(root=bsrscd))
    return p
