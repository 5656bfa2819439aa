"""Evaluation of exported policies, inside the package (scripts are thin CLIs over it).

Controller tracking (paper Table II, issue 12): `rows` (what is commanded and which rows are reported),
`stats` (errors, bins, the result rows), `tracking` (the mujoco_warp env, every row in one batched
pass), `deployed` (the same rows through `helom.deploy` in plain MuJoCo), `report` (one call for either
back end, the printed table, the error-vs-command figure).

Planner pushing (paper Table I, Figs. 3-5, issue 14): `push_scenarios` (scripted worlds), `push_rollout`
(the one rollout loop, recorded on the device; the figures' traces), `push_episodes` (Table I's first
episodes of a rollout), `push` (Table I, the disturbance test, out-of-distribution objects),
`push_summaries` (what a method's episodes say beyond success: by object, contacts, tilts, time-outs),
`push_report` (console output).
"""
