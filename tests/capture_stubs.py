"""Test stand-ins for graph capture, shared by the graph tests of tests/sim and tests/envs."""


class FailingCapture:
    """Stands in for wp.ScopedCapture where a capture fails (e.g. a host sync inside the step)."""

    def __init__(self, *args, **kwargs):
        pass

    def __enter__(self):
        raise RuntimeError("capture invalidated")

    def __exit__(self, *exc):
        return False
