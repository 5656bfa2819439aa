"""Sim-to-real gap workflow (issues 4, 15): measured-log format, replay, effect library, fitting
simulators as faithful as the replay (Warp chain dynamics with adjoints, diffsim.py + chain.py; MuJoCo
itself for floating-base logs, mjfit.py), effect selection on held-out segments and operating points,
model writer, actuator network, and the hidden-effect benchmark (plants.py, benchmark.py).

Entry points: `recording.load_recording`, `convert.convert_all`, `workflow.run_workflow`,
`benchmark_score.run_case`, `baselines.fit_fixed`, `actuator_net.train`; the Warp actuator-network
kernels are in `kernels/actuator_net.py`.
"""
