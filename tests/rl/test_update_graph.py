"""helom/rl/update_graph.py's fallback: a capture that fails (here: no CUDA device, so torch cannot
create a graph) warns once and runs every step eagerly, the failed step's own work included. The
captured path itself is checked against eager training on a GPU
(tests/rl/test_rl_cuda.py::test_cuda_graph_update_matches_eager)."""

import warnings

import pytest
import torch

from helom.rl.update_graph import GraphedMiniBatchStep

pytestmark = pytest.mark.skipif(torch.cuda.is_available(), reason="the fallback is forced by having no GPU")


def test_failed_capture_falls_back_to_eager_steps():
    seen = []
    step = GraphedMiniBatchStep(lambda idx: seen.append(idx.clone()), torch.device("cpu"), warmup=0)
    with pytest.warns(RuntimeWarning, match="capture failed"):
        step(torch.tensor([4, 5, 6]))
    assert step.mode == "eager" and step.graph is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no second warning, no second attempt: eager from now on
        step(torch.tensor([7, 8, 9]))
    assert [s.tolist() for s in seen] == [[4, 5, 6], [7, 8, 9]]
