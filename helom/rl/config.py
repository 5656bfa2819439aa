"""Training configuration: nested dataclasses, one docstring per field.

Defaults follow rsl_rl's legged-robot settings. `controller_config()` and `planner_config()` give the two
HeLoM set-ups (paper Sec. III-C): the Controller with the DreamWaQ estimator, the Planner with several
critics and the L2C2 smoothness loss `L_smooth`.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from dataclasses import dataclass, field
from typing import Any


@dataclass
class PPOConfig:
    """Clipped PPO hyperparameters (Schulman et al. 2017), rsl_rl legged defaults."""

    learning_rate: float = 1e-3
    """Initial Adam learning rate of actor and critics; adapted when `schedule == "adaptive"`."""
    schedule: str = "adaptive"
    """"adaptive": scale the learning rate by 1.5 to keep the mean KL near `desired_kl` (rsl_rl); "fixed"."""
    desired_kl: float = 0.01
    """Target KL(pi_old || pi_new) per mini-batch for the adaptive schedule."""
    min_learning_rate: float = 1e-5
    """Lower bound of the adaptive learning rate."""
    max_learning_rate: float = 1e-2
    """Upper bound of the adaptive learning rate."""
    lr_on_device: bool = True
    """Keep the learning rate on the device, a tensor the (fused) Adam step reads, and adapt it there
    from the mini-batch's KL: no host sync per mini-batch. False: rsl_rl's way, a Python float set from
    `kl.item()` after every mini-batch (unfused Adam). The same schedule either way; on the H200 the
    read-back was 17 % of a planner update (docs/PERFORMANCE.md, the PPO update)."""
    cuda_graph: bool = False
    """On CUDA, run each mini-batch step (gather, forward, losses, backward, gradient clips, Adam, the
    rate's adaptation) as one replayed CUDA graph (helom/rl/update_graph.py): the update's launches
    from the host go away. Needs lr_on_device with the adaptive schedule, and no torch.distributed
    (eager there). On an H200 a 16384-env planner update took 0.156 s against 0.239 s eager
    (scripts/bench_update.py's `graph` variant, docs/PERFORMANCE.md); off until its GPU test
    (tests/rl/test_rl_cuda.py::test_cuda_graph_update_matches_eager: the same training as eager) passes."""
    clip_param: float = 0.2
    """PPO ratio clip epsilon; also the value-clipping range."""
    gamma: float = 0.99
    """Discount factor."""
    lam: float = 0.95
    """GAE lambda."""
    num_learning_epochs: int = 5
    """Passes over the rollout per iteration."""
    num_mini_batches: int = 4
    """Mini-batches per epoch (the rollout of num_envs * num_steps_per_env samples is split evenly)."""
    value_loss_coef: float = 1.0
    """Weight of the (summed over critics) value loss."""
    use_clipped_value_loss: bool = True
    """Clip the value update around the rollout value estimate, as in rsl_rl."""
    entropy_coef: float = 0.01
    """Entropy bonus weight."""
    max_grad_norm: float = 1.0
    """Gradient-norm clip, applied to the actor and to the critics separately."""
    normalize_advantage_per_mini_batch: bool = False
    """Normalize advantages per mini-batch instead of over the whole rollout."""
    tf32: bool = True
    """On CUDA, let the update's matrix products use TF32 tensor cores (10-bit mantissa products, fp32
    sums), as mjlab's rsl_rl runs do: the update's 20 mini-batch passes are most of a 16384-env planner
    iteration in fp32. Only the update: rollouts (the actions the envs and the evaluations see, the frozen
    controller inside the planner's step) stay fp32. Gradient noise of PPO is orders above TF32's error."""


@dataclass
class L2C2Config:
    """Smoothness regularization `L_smooth` (paper Sec. III-C-2, after Kobayashi 2022, L2C2)."""

    enabled: bool = False
    """Add L_smooth = lambda_pi D(pi(s_t), pi(s_bar)) + lambda_V sum_i D(V_i(s_t), V_i(s_bar)) to the loss."""
    lambda_pi: float = 1.0
    """lambda_pi: weight of the squared distance between action means at s_t and the virtual state s_bar."""
    lambda_V: float = 0.1
    """lambda_V: weight of the summed squared value differences of all critics V_phi_i."""


@dataclass
class CriticConfig:
    """One critic V_phi_i. Critic i regresses the discounted return of reward column i."""

    name: str = "value"
    """Name used in logs (`Loss/value_<name>`)."""
    obs_key: str = "critic"
    """Observation key the critic reads (privileged state s_t)."""
    advantage_weight: float = 1.0
    """Weight of this critic's normalized advantage in the policy-gradient advantage sum."""
    description: str = "return of the whole reward"
    """What the critic estimates, for humans and the saved config."""


@dataclass
class ModelConfig:
    """Actor-critic networks."""

    actor_obs_key: str = "policy"
    """Observation key of the actor input (o_t^c for the Controller)."""
    actor_hidden_dims: list[int] = field(default_factory=lambda: [512, 256, 128])
    """Hidden layer widths of the Gaussian actor's mean network."""
    critic_hidden_dims: list[int] = field(default_factory=lambda: [512, 256, 128])
    """Hidden layer widths of every critic."""
    activation: str = "elu"
    """Hidden activation: elu, relu, selu, tanh, leaky_relu, gelu, silu."""
    init_noise_std: float = 1.0
    """Initial action standard deviation (the learnable, state-independent log-std starts at its log)."""
    normalize_obs: bool = True
    """Running mean/var normalization of actor and critic inputs (folded into the export)."""
    critics: list[CriticConfig] = field(default_factory=lambda: [CriticConfig()])
    """Critics V_phi_i; with more than one, the env returns rewards of shape (N, len(critics))."""


@dataclass
class EstimatorConfig:
    """DreamWaQ context-aided estimator (Nahrendra et al. 2023), trained jointly with PPO."""

    enabled: bool = False
    """Use the estimator: the actor consumes [o_t, v_t, z_t]."""
    history_length: int = 11
    """H: frames o_{t-H+1..t} fed to the encoder (11 for the paper's o_{t-10:t})."""
    velocity_dim: int = 3
    """Size of v_t, regressed to the true base linear velocity in the base frame."""
    latent_dim: int = 16
    """Size of the latent z_t."""
    encoder_hidden_dims: list[int] = field(default_factory=lambda: [256, 128])
    """Hidden layer widths of the VAE encoder."""
    decoder_hidden_dims: list[int] = field(default_factory=lambda: [128, 256])
    """Hidden layer widths of the decoder that reconstructs o_{t+1} from [v_t, z_t]."""
    activation: str = "elu"
    """Hidden activation of encoder and decoder."""
    learning_rate: float = 1e-3
    """Adam learning rate of the estimator's own optimizer."""
    kl_weight: float = 1.0
    """beta of the beta-VAE KL term (KL and reconstruction are both per-element means)."""
    max_grad_norm: float = 1.0
    """Gradient-norm clip of the estimator."""
    target_obs_key: str = "estimator_target"
    """Observation key of the true base linear velocity (regression target of v_t)."""


@dataclass
class RunnerConfig:
    """Everything the OnPolicyRunner needs."""

    seed: int = 1
    """Seeds torch, numpy and random before the networks are built."""
    num_steps_per_env: int = 24
    """Rollout length per env and iteration."""
    max_iterations: int = 1500
    """Iterations run by `learn()` when it is called without a count."""
    save_interval: int = 50
    """Write a checkpoint every this many iterations (and at the end of `learn()`); scripts/train.py's
    --max-minutes budget is checked after every this many iterations."""
    check_for_nan: bool = True
    """Raise on NaN/Inf in observations, rewards, actions and losses (one host sync per step)."""
    progress_bar: bool = True
    """Show a tqdm progress bar over iterations."""
    log_every: int = 1
    """Print the console line every this many iterations (TensorBoard gets every iteration)."""
    experiment_name: str = "helom"
    """Free-form name written into logs and checkpoints."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    """PPO hyperparameters."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """Actor-critic networks."""
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    """DreamWaQ estimator (Controller)."""
    l2c2: L2C2Config = field(default_factory=L2C2Config)
    """L2C2 smoothness loss (Planner)."""

    def validate(self) -> None:
        """Raise ValueError naming the field when the configuration is inconsistent."""
        if self.num_steps_per_env < 1:
            raise ValueError(f"RunnerConfig.num_steps_per_env must be >= 1, got {self.num_steps_per_env}")
        if self.save_interval < 1:
            raise ValueError(f"RunnerConfig.save_interval must be >= 1, got {self.save_interval}")
        if self.ppo.schedule not in ("adaptive", "fixed"):
            raise ValueError(f"PPOConfig.schedule must be 'adaptive' or 'fixed', got {self.ppo.schedule!r}")
        if self.ppo.num_mini_batches < 1 or self.ppo.num_learning_epochs < 1:
            raise ValueError("PPOConfig.num_mini_batches and num_learning_epochs must be >= 1")
        if not self.model.critics:
            raise ValueError("ModelConfig.critics must name at least one critic")
        names = [c.name for c in self.model.critics]
        if len(set(names)) != len(names):
            raise ValueError(f"ModelConfig.critics names must be unique, got {names}")
        if self.estimator.enabled and self.estimator.history_length < 1:
            raise ValueError(
                f"EstimatorConfig.history_length must be >= 1, got {self.estimator.history_length}"
            )
        if self.model.init_noise_std <= 0:
            raise ValueError(f"ModelConfig.init_noise_std must be > 0, got {self.model.init_noise_std}")


def controller_config(**overrides: Any) -> RunnerConfig:
    """Controller: DreamWaQ estimator on (H=11, v 3, z 16), one critic, entropy 0.01."""
    cfg = RunnerConfig(experiment_name="controller", estimator=EstimatorConfig(enabled=True))
    return dataclasses.replace(cfg, **overrides)


def planner_config(critics: list[CriticConfig] | None = None, **overrides: Any) -> RunnerConfig:
    """Planner: no estimator, L2C2 on, several critics (one CriticConfig per reward group), entropy 0.005."""
    model = ModelConfig(critics=critics if critics is not None else [CriticConfig()])
    cfg = RunnerConfig(
        experiment_name="planner",
        ppo=PPOConfig(entropy_coef=0.005),
        model=model,
        l2c2=L2C2Config(enabled=True),
    )
    return dataclasses.replace(cfg, **overrides)


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """Plain-dict (JSON-able) form of a config dataclass."""
    return dataclasses.asdict(cfg)


def config_from_dict(cls: type, data: dict[str, Any], _path: str = "") -> Any:
    """Rebuild a config dataclass from `config_to_dict` output; unknown keys raise naming the field."""
    if not isinstance(data, dict):
        raise TypeError(f"config{_path}: expected a dict for {cls.__name__}, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"config{_path}: unknown field(s) {sorted(unknown)} for {cls.__name__}")
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _convert(hints[name], value, f"{_path}.{name}")
    return cls(**kwargs)


def _convert(tp: Any, value: Any, path: str) -> Any:
    if dataclasses.is_dataclass(tp):
        return config_from_dict(tp, value, path)
    origin = typing.get_origin(tp)
    if origin is list:
        (item_tp,) = typing.get_args(tp)
        return [_convert(item_tp, v, f"{path}[{i}]") for i, v in enumerate(value)]
    if origin in (typing.Union, types.UnionType):
        return value
    return value


def apply_overrides(cfg: Any, assignments: list[str], what: str = "config") -> Any:
    """A copy of dataclass `cfg` with dotted-path assignments applied, e.g. "rewards.sigma_xy=0.1".

    Values are JSON (numbers, true/false, null, lists, quoted strings); a bare word is taken as a string.
    Each value is checked against the field's annotation (int, float, bool, str, Literal, list, tuple,
    optional); an int is accepted for a float, a JSON list for a tuple. Works on frozen dataclasses (copies
    with dataclasses.replace). An unknown field or a bad value raises ValueError naming the path, the
    fields that exist or the type expected."""
    for item in assignments:
        path, sep, text = item.partition("=")
        if not sep or not path:
            raise ValueError(f"{what} override {item!r}: expected FIELD.SUBFIELD=VALUE")
        cfg = set_path(cfg, path, parse_value(text), what)
    return cfg


def parse_value(text: str) -> Any:
    """The value of a FIELD=VALUE override: JSON, or the text itself (a bare word is a string)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def set_path(cfg: Any, path: str, value: Any, what: str = "config") -> Any:
    """A copy of dataclass `cfg` with the field at dotted `path` set to `value` (checked as in
    `apply_overrides`)."""
    return _replace_path(cfg, path.split("."), value, what, path)


def _replace_path(obj: Any, keys: list[str], value: Any, what: str, full: str) -> Any:
    if not dataclasses.is_dataclass(obj):
        raise ValueError(f"{what} override {full!r}: {type(obj).__name__} has no fields")
    names = [f.name for f in dataclasses.fields(obj)]
    if keys[0] not in names:
        raise ValueError(f"{what} override {full!r}: no field {keys[0]!r} in {type(obj).__name__} ({names})")
    old = getattr(obj, keys[0])
    if len(keys) > 1:
        value = _replace_path(old, keys[1:], value, what, full)
    elif dataclasses.is_dataclass(old):
        raise ValueError(f"{what} override {full!r}: {keys[0]!r} is a group; set one of its fields")
    else:
        try:
            hint = typing.get_type_hints(type(obj)).get(keys[0], typing.Any)
        except Exception:  # annotations naming what only type checkers import: check against the default
            hint = typing.Any
        value = _checked(hint, value, old, f"{what} override {full!r}")
    return dataclasses.replace(obj, **{keys[0]: value})


_BAD = object()


def _checked(hint: Any, value: Any, old: Any, where: str) -> Any:
    """`value` converted to `hint` (float from int, tuple from list), or ValueError naming the type."""
    if hint is typing.Any:  # no usable annotation: the default's type decides
        if old is None:
            return value
        hint = type(old)
    out = _coerce(hint, value)
    if out is _BAD:
        raise ValueError(f"{where}: expected {_type_name(hint)} like the default {old!r}, got {value!r}")
    return out


def _coerce(tp: Any, value: Any) -> Any:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is typing.Any:
        return value
    if tp is type(None):
        return None if value is None else _BAD
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            out = _coerce(arg, value)
            if out is not _BAD:
                return out
        return _BAD
    if origin is typing.Literal:
        return value if value in args else _BAD
    if tp is bool:
        return value if isinstance(value, bool) else _BAD
    if tp is int:
        return value if isinstance(value, int) and not isinstance(value, bool) else _BAD
    if tp is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        return float(value) if ok else _BAD
    if origin in (list, tuple) or tp in (list, tuple):
        if not isinstance(value, (list, tuple)):
            return _BAD
        if not args:
            items = list(value)
        elif origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
            if len(args) != len(value):
                return _BAD
            items = [_coerce(a, v) for a, v in zip(args, value, strict=True)]
        else:
            items = [_coerce(args[0], v) for v in value]
        if any(v is _BAD for v in items):
            return _BAD
        return tuple(items) if (origin or tp) is tuple else items
    if origin is dict or tp is dict:
        return value if isinstance(value, dict) else _BAD
    if isinstance(tp, type):
        if dataclasses.is_dataclass(tp):
            return _BAD
        return value if isinstance(value, tp) else _BAD
    return value  # an annotation this checker does not know (a TypeVar, a callable): taken as given


def _type_name(tp: Any) -> str:
    if isinstance(tp, type) and not typing.get_args(tp):
        return tp.__name__
    return str(tp).replace("typing.", "")
