"""helom/rl/update_graph.py and PPOConfig.cuda_graph on the CPU: a capture that fails (here: no
CUDA device, so torch cannot create a graph) warns once and runs every step eagerly, the failed
step's own work included; a graph with a host-float learning rate under the adaptive schedule is
refused at construction. The captured path itself is checked against eager training on a GPU
(tests/rl/test_rl_cuda.py::test_cuda_graph_update_matches_eager)."""

import warnings

import pytest
import torch
from tiny_ppo import tiny_planner_ppo

from helom.rl.update_graph import GraphedMiniBatchStep


@pytest.mark.skipif(torch.cuda.is_available(), reason="the fallback is forced by having no GPU")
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


def test_graph_with_a_host_float_rate_is_refused():
    # a graph bakes a Python-float rate in at its capture: the adaptive schedule could not move it
    with pytest.raises(ValueError, match="cuda_graph with the adaptive schedule needs lr_on_device"):
        tiny_planner_ppo(cuda_graph=True, lr_on_device=False)
    tiny_planner_ppo(cuda_graph=True, lr_on_device=False, schedule="fixed")  # nothing to move: allowed
