"""Sim-to-real gap workflow (issue 4): measured-log format, replay, effect library, differentiable
actuator + joint simulator, effect selection, model writer, actuator network.

Entry points: `recording.load_recording`, `convert.convert_all`, `workflow.run_workflow`,
`actuator_net.train`; the Warp actuator-network kernels are in `kernels/actuator_net.py`.
"""
