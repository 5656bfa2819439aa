"""Training set-up of both stages: one config tree per stage (`config`), named presets such as the
Table I ablations (`presets`), the env + runner builders (`build`) and the loop around
`OnPolicyRunner.learn` (`loop`). scripts/train.py is a command line over this package.

Importing the package loads nothing heavy; `config` imports the env config dataclasses.
"""
