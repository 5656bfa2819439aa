"""RL tests: tiny networks run fastest (and without thread contention on the shared 2-core machines)
on one intra-op thread; restored afterwards for other test folders."""

import pytest
import torch


@pytest.fixture(autouse=True)
def _one_torch_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)
