"""Side-by-side benchmark against mjlab (issue 18): see scripts/bench_peer.py and docs/PERFORMANCE.md."""
