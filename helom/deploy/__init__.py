"""Deployment of exported HeLoM policies on plain MuJoCo / a robot's computer (numpy + torch, no Warp).

sidecar: the policy's JSON sidecar; observation: o_t^c from MjData; runner: the control loop.
"""
