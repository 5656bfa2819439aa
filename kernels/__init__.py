"""Reusable Warp kernels for legged-robot RL tasks (observations, rewards, commands, randomization).

Nothing here imports helom or knows about Daisy: every kernel takes joint, foot and body index
arrays and sizes as inputs, so another legged task can launch the same kernels on its own model.
"""
