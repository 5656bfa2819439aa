"""Paper figures and tables regenerated from the committed checkpoints (`scripts/make_figures.py`).

One module per output: table1 (Table I), table2 (Table II), fig3 (one complete push), fig4
(representative scenarios), fig5 (disturbance test), sim2real (gap workflow before/after),
controller_walk (the committed controller in plain MuJoCo). push (scripted scenarios and recorded
rollouts on the PlannerEnv), marks (renders with markers), plots (2D drawing), tables (Markdown /
LaTeX), checkpoints (where the policies are), common (context, sidecars) and runner (the command)
serve them. Every output gets a JSON sidecar with the command, seed and checkpoint sha256s.
"""
