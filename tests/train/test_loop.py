"""helom.train.loop.learn's wall-time budget, on a fake runner and a fake clock (no timing asserted:
the clock only advances when the fake runner says so)."""

from __future__ import annotations

from helom.train import loop


class _Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class _Runner:
    """learn(n) advances the clock by `first_s` for the run's first iteration (kernel compilation and
    graph capture on a bare machine) and by `steady_s` for every other one, and returns the records."""

    def __init__(self, clock: _Clock, first_s: float, steady_s: float):
        self.clock, self.first_s, self.steady_s, self.iteration = clock, first_s, steady_s, 0

    def learn(self, n: int) -> list[dict[str, float]]:
        records = []
        for _ in range(n):
            dt = self.first_s if self.iteration == 0 else self.steady_s
            self.clock.now += dt
            self.iteration += 1
            records.append({"Perf/collection_time": 0.8 * dt, "Perf/learn_time": 0.2 * dt})
        return records


def _run(monkeypatch, first_s: float, steady_s: float, minutes: float, chunk: int = 10) -> int:
    clock = _Clock()
    monkeypatch.setattr(loop.time, "monotonic", clock)
    runner = _Runner(clock, first_s, steady_s)
    loop.learn(runner, iterations=100_000, max_minutes=minutes, chunk=chunk)
    return runner.iteration


def test_a_slow_first_iteration_does_not_end_the_budget_after_one_chunk(monkeypatch):
    # 200 s of start-up, then 1 s per iteration, 5 minutes: the first chunk ends at 209 s, each later
    # one takes 10 s, the tenth ends at 299 s and an eleventh would pass 300 s: 100 iterations.
    # Counting the start-up as a steady chunk (209 s per chunk) stopped after the first 10.
    assert _run(monkeypatch, first_s=200.0, steady_s=1.0, minutes=5.0) == 100


def test_steady_iterations_fill_the_budget_and_stop_before_it(monkeypatch):
    # 6 s per iteration, 60 s per chunk, 10 minutes: the tenth chunk ends at 600 s, an eleventh would
    # pass the budget.
    assert _run(monkeypatch, first_s=6.0, steady_s=6.0, minutes=10.0) == 100


def test_no_budget_runs_every_iteration(monkeypatch):
    clock = _Clock()
    monkeypatch.setattr(loop.time, "monotonic", clock)
    runner = _Runner(clock, 100.0, 1.0)
    calls = []
    loop.learn(
        runner, iterations=25, max_minutes=None, chunk=10, on_chunk=lambda: calls.append(runner.iteration)
    )
    assert runner.iteration == 25 and calls == [10, 20, 25]
