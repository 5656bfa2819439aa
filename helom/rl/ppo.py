"""Clipped PPO with value clipping, entropy bonus, adaptive-KL learning rate and several critics, plus
the optional L2C2 smoothness loss `L_smooth` (Planner) and the jointly trained DreamWaQ estimator
(Controller).
"""

from __future__ import annotations

import torch
from torch import nn

from .config import EstimatorConfig, L2C2Config, PPOConfig
from .estimator import DreamWaQEstimator
from .models import ActorCritic, gaussian_entropy, gaussian_kl, gaussian_log_prob
from .storage import Batch, RolloutStorage, normalize_per_critic
from .update_graph import GraphedMiniBatchStep


def _masked_mean(x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    w = valid.to(x.dtype)
    return (x * w).sum() / w.sum().clamp(min=1.0)


def l2c2_virtual_obs(
    obs: dict[str, torch.Tensor], next_obs: dict[str, torch.Tensor], keys: list[str], u: torch.Tensor
) -> dict[str, torch.Tensor]:
    """L2C2's virtual state s_bar = s_t + u (s_{t+1} - s_t) for every observation key in `keys`."""
    return {k: obs[k] + u * (next_obs[k] - obs[k]) for k in keys}


def forward_with_virtual(
    model: ActorCritic,
    obs: dict[str, torch.Tensor],
    bar: dict[str, torch.Tensor],
    actor_extra: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """(mean, values) at s_t and (mean_bar, values_bar) at s_bar with one pass per network over both
    batches stacked: the same products as two passes, half the kernel launches (the PPO update on the
    GPU is a third launch gaps, docs/PERFORMANCE.md). The estimator input is held at its step-t value."""
    B = obs[model.actor_obs_key].shape[0]
    both = {k: torch.cat([obs[k], bar[k]]) for k in model.obs_keys}
    extra = None if actor_extra is None else torch.cat([actor_extra, actor_extra])
    mean2 = model.action_mean(both[model.actor_obs_key], extra)
    values2 = model.values(both)
    return mean2[:B], values2[:B], mean2[B:], values2[B:]


def l2c2_distances(
    mean: torch.Tensor,
    mean_bar: torch.Tensor,
    values: torch.Tensor,
    values_bar: torch.Tensor,
    valid: torch.Tensor,
    lambda_pi: float,
    lambda_V: float,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(L_smooth, D_pi mean, D_V mean) from the network outputs at s_t and s_bar (l2c2_smoothness_loss)."""
    D_pi = _masked_mean((mean - mean_bar).square().sum(-1), valid)
    D_V = _masked_mean((values - values_bar).square().sum(-1), valid)
    return lambda_pi * D_pi + lambda_V * D_V, D_pi, D_V


def l2c2_smoothness_loss(
    model: ActorCritic,
    obs: dict[str, torch.Tensor],
    next_obs: dict[str, torch.Tensor],
    valid: torch.Tensor,
    lambda_pi: float,
    lambda_V: float,
    actor_extra: torch.Tensor | None = None,
    u: torch.Tensor | None = None,
    mean: torch.Tensor | None = None,
    values: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """L2C2 smoothness loss of the paper (Sec. III-C-2):
    L_smooth = lambda_pi D(pi(s_t), pi(s_bar)) + lambda_V sum_i D(V_phi_i(s_t), V_phi_i(s_bar)).

    s_bar = s_t + u (s_{t+1} - s_t), u ~ U(0, 1) per sample, the same u for the actor's and the critics'
    observations. D is the squared Euclidean distance of the action means / the squared value difference.
    Samples whose s_{t+1} starts a new episode (`valid` False) are excluded. The estimator input (if any) is
    held at its step-t value: the virtual state perturbs the observation only.
    `mean`/`values` at s_t may be passed when already computed. Returns (L_smooth, D_pi mean, D_V mean).
    (PPO's update computes both states in one pass per network: forward_with_virtual, l2c2_distances.)
    """
    a_key = model.actor_obs_key
    B = obs[a_key].shape[0]
    if u is None:
        u = torch.rand(B, 1, device=obs[a_key].device)
    bar = l2c2_virtual_obs(obs, next_obs, model.obs_keys, u)
    if mean is None or values is None:
        mean, values, mean_bar, values_bar = forward_with_virtual(model, obs, bar, actor_extra)
    else:
        mean_bar = model.action_mean(bar[a_key], actor_extra)
        values_bar = model.values(bar)
    return l2c2_distances(mean, mean_bar, values, values_bar, valid, lambda_pi, lambda_V)


class PPO:
    """Owns the actor-critic, the optional estimator, their optimizers and the rollout storage."""

    def __init__(
        self,
        actor_critic: ActorCritic,
        cfg: PPOConfig,
        l2c2: L2C2Config | None = None,
        estimator: DreamWaQEstimator | None = None,
        estimator_cfg: EstimatorConfig | None = None,
        estimator_target_key: str = "estimator_target",
    ) -> None:
        self.actor_critic = actor_critic
        self.cfg = cfg
        self.l2c2 = l2c2 if l2c2 is not None else L2C2Config()
        self.estimator = estimator
        self.estimator_cfg = estimator_cfg if estimator_cfg is not None else EstimatorConfig()
        self.estimator_target_key = estimator_target_key
        device = next(actor_critic.parameters()).device
        # the learning rate the optimizer reads: with lr_on_device this very tensor (never rebound, so the
        # adaptive schedule updates it in place and a captured step would see it); else a float per group
        self._lr = torch.tensor(float(cfg.learning_rate), device=device)
        if cfg.cuda_graph and cfg.schedule == "adaptive" and not cfg.lr_on_device:
            raise ValueError(
                "PPOConfig.cuda_graph with the adaptive schedule needs lr_on_device: a graph bakes a "
                "Python-float learning rate in at its capture"
            )
        # a captured step must find Adam's step counts on the device (capturable)
        self._graphable = cfg.cuda_graph and device.type == "cuda"
        if cfg.lr_on_device:
            self.optimizer = torch.optim.Adam(
                actor_critic.parameters(), lr=self._lr, fused=True, capturable=self._graphable
            )
        else:
            self.optimizer = torch.optim.Adam(
                actor_critic.parameters(), lr=cfg.learning_rate, capturable=self._graphable
            )
        self.estimator_optimizer = (
            torch.optim.Adam(
                estimator.parameters(), lr=self.estimator_cfg.learning_rate, capturable=self._graphable
            )
            if estimator is not None
            else None
        )
        self._graph: GraphedMiniBatchStep | None = None
        self._graph_sums: dict[str, torch.Tensor] = {}  # the captured step adds its losses into these
        weights = [c.advantage_weight for c in actor_critic.critic_specs]
        self.advantage_weights = torch.tensor(weights, device=device)
        self.storage: RolloutStorage | None = None
        self.distributed = None
        """helom.rl.distributed.DistributedContext when this is one rank of a torch.distributed job."""

    @property
    def device(self) -> torch.device:
        return self.advantage_weights.device

    @property
    def update_mode(self) -> str:
        """How the last update ran its mini-batch steps: "graph" (replayed CUDA graph, PPOConfig.cuda_graph)
        or "eager" (also after a capture that failed, or before the first update)."""
        g = self._graph
        return "graph" if g is not None and g.mode == "graph" and g.graph is not None else "eager"

    @property
    def learning_rate(self) -> float:
        """The current learning rate of actor and critics (with lr_on_device, a host read of the device
        value; else the Python float of the groups, no device work: host_lr stays the old update)."""
        return float(self.optimizer.param_groups[0]["lr"])

    @learning_rate.setter
    def learning_rate(self, value: float) -> None:
        if self.cfg.lr_on_device:
            self._lr.fill_(float(value))
        for g in self.optimizer.param_groups:
            g["lr"] = self._lr if self.cfg.lr_on_device else float(value)

    def _adapt_learning_rate(self, kl_mean: torch.Tensor) -> None:
        """rsl_rl's adaptive schedule: the rate / 1.5 above twice the desired KL, x 1.5 below half of it,
        within [min_learning_rate, max_learning_rate]. rsl_rl also requires kl > 0, but in float32 a
        tiny update gives a KL of exactly 0, which then pins the rate at its floor: a zero KL means
        "step too small"."""
        cfg = self.cfg
        hi, lo = cfg.desired_kl * 2.0, cfg.desired_kl / 2.0
        if cfg.lr_on_device:
            lr = self._lr
            down = (lr / 1.5).clamp(min=cfg.min_learning_rate)
            up = (lr * 1.5).clamp(max=cfg.max_learning_rate)
            lr.copy_(torch.where(kl_mean > hi, down, torch.where(kl_mean < lo, up, lr)))
            return
        kl, lr = kl_mean.item(), self.learning_rate  # the host sync lr_on_device avoids
        if kl > hi:
            self.learning_rate = max(cfg.min_learning_rate, lr / 1.5)
        elif kl < lo:
            self.learning_rate = min(cfg.max_learning_rate, lr * 1.5)

    def init_storage(self, num_envs: int, num_steps: int, obs_dims: dict[str, int], num_actions: int) -> None:
        """obs_dims: sizes of the keys the model (and the estimator target) reads."""
        keys = list(self.actor_critic.obs_keys)
        hist = None
        extra = 0
        if self.estimator is not None:
            keys.append(self.estimator_target_key)
            hist = (self.estimator.history_length, self.estimator.obs_dim)
            extra = self.estimator.output_dim
        self.storage = RolloutStorage(
            num_envs,
            num_steps,
            {k: obs_dims[k] for k in dict.fromkeys(keys)},
            num_actions,
            self.actor_critic.num_critics,
            self.device,
            extra_dim=extra,
            history_shape=hist,
        )
        self._graph, self._graph_sums = None, {}  # a captured step reads the old buffers

    # ----------------------------------------------------------------------------------------- rollout
    def estimator_input(self, history: torch.Tensor) -> torch.Tensor:
        """Normalize a raw history (B, H, D) with the actor's observation statistics."""
        return self.actor_critic.normalize(self.actor_critic.actor_obs_key, history)

    def actor_extra(self, history: torch.Tensor | None) -> torch.Tensor | None:
        if self.estimator is None:
            return None
        if history is None:
            raise ValueError("PPO: the estimator is enabled, so act() needs the observation history")
        return self.estimator(self.estimator_input(history)).detach()

    def act(self, obs: dict[str, torch.Tensor], history: torch.Tensor | None = None) -> torch.Tensor:
        """Sample actions for raw obs (and raw history when the estimator is on); records the step."""
        ac = self.actor_critic
        extra = self.actor_extra(history)
        mean = ac.action_mean(obs[ac.actor_obs_key], extra)
        std = ac.actor.std.expand_as(mean)
        actions = mean + std * torch.randn_like(mean)
        log_prob = gaussian_log_prob(actions, mean, ac.actor.log_std)
        values = ac.values(obs)
        self.storage.add_policy_step(obs, actions, log_prob, mean, std, values, extra, history)
        return actions

    def act_inference(
        self, obs: dict[str, torch.Tensor], history: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Deterministic action (the mean), as exported."""
        ac = self.actor_critic
        return ac.action_mean(obs[ac.actor_obs_key], self.actor_extra(history))

    def process_env_step(
        self, rewards: torch.Tensor, dones: torch.Tensor, time_outs: torch.Tensor | None = None
    ) -> None:
        """rewards (N,) or (N, K); dones (N,) bool; time_outs (N,) bool.

        On a time-out the episode is cut, not ended: bootstrap with gamma * V(s_t) (rsl_rl's approximation of
        V(s_{t+1}), whose observation the auto-reset already replaced).
        """
        st = self.storage
        K = self.actor_critic.num_critics
        if rewards.dim() == 1:
            rewards = rewards.unsqueeze(-1)
        if rewards.shape != (st.num_envs, K):
            raise ValueError(
                f"PPO: rewards must be ({st.num_envs},) or ({st.num_envs}, {K}) for {K} critic(s) "
                f"{self.actor_critic.critic_names}, got {tuple(rewards.shape)}"
            )
        rewards = rewards.to(torch.float32)
        if time_outs is not None:
            rewards = rewards + self.cfg.gamma * st.values[st.step] * time_outs.view(-1, 1).to(rewards.dtype)
        st.add_env_step(rewards, dones.bool())

    def compute_returns(self, last_obs: dict[str, torch.Tensor]) -> None:
        st = self.storage
        st.set_last_obs(last_obs)
        last_values = self.actor_critic.values(last_obs)
        st.compute_returns(
            last_values, self.cfg.gamma, self.cfg.lam, not self.cfg.normalize_advantage_per_mini_batch
        )

    # ------------------------------------------------------------------------------------------ update
    def update(self) -> dict[str, float]:
        """PPO epochs over the rollout, estimator steps on the same mini-batches, then normalizer update
        (TF32 matrix products on CUDA when `PPOConfig.tf32`, restored after)."""
        flags = torch.backends.cuda.matmul
        before = flags.allow_tf32
        flags.allow_tf32 = self.cfg.tf32 and self.device.type == "cuda"
        try:
            return self._update()
        finally:
            flags.allow_tf32 = before

    def _update(self) -> dict[str, float]:
        cfg = self.cfg
        ac = self.actor_critic
        st = self.storage
        if self._graphable and self.distributed is None:
            sums = self._graph_sums
            for v in sums.values():
                v.zero_()  # in place: the captured step adds into these very tensors
            if self._graph is None:
                self._graph = GraphedMiniBatchStep(
                    lambda i: self._mini_batch_step(st.batch_at(i), sums), self.device
                )
            step = self._graph
        else:
            sums = {}
            step = lambda i: self._mini_batch_step(st.batch_at(i), sums)  # noqa: E731
        n_updates = 0
        for idx in st.mini_batch_indices(cfg.num_mini_batches, cfg.num_learning_epochs):
            step(idx)
            n_updates += 1

        # Statistics change only here, after the update, so the rollout and the update above saw the same
        # normalization and the PPO ratio is exact.
        rollout_obs = {k: v[: st.num_steps] for k, v in st.obs.items()}
        if self.distributed is not None:
            self.distributed.update_normalizers(ac, rollout_obs)
        else:
            ac.update_normalizers(rollout_obs)
        st.clear()
        names = list(sums)
        means = (torch.stack([sums[k] for k in names]) / n_updates).tolist()
        out = dict(zip(names, means, strict=True))
        out["learning_rate"] = self.learning_rate
        return out

    def _mini_batch_step(self, batch: Batch, sums: dict[str, torch.Tensor]) -> None:
        """One PPO (and estimator) gradient step on `batch`, its losses added into `sums` (in place once
        there: the CUDA graph of this step, update_graph.py, keeps adding into the same tensors)."""
        cfg = self.cfg
        ac = self.actor_critic
        a_key = ac.actor_obs_key

        def acc(name: str, value: torch.Tensor) -> None:
            if name in sums:
                sums[name].add_(value.detach())
            else:
                sums[name] = value.detach().clone()

        adv = batch.advantages
        if cfg.normalize_advantage_per_mini_batch:
            adv = normalize_per_critic(adv)
        advantage = (adv * self.advantage_weights).sum(-1)

        if self.l2c2.enabled:
            # s_t and L2C2's s_bar in one pass per network (forward_with_virtual)
            u = torch.rand(batch.obs[a_key].shape[0], 1, device=batch.obs[a_key].device)
            bar = l2c2_virtual_obs(batch.obs, batch.next_obs, ac.obs_keys, u)
            mean, values, mean_bar, values_bar = forward_with_virtual(ac, batch.obs, bar, batch.actor_extra)
        else:
            mean = ac.action_mean(batch.obs[a_key], batch.actor_extra)
            values = ac.values(batch.obs)
        log_std = ac.actor.log_std
        std = log_std.exp().expand_as(mean)
        log_prob = gaussian_log_prob(batch.actions, mean, log_std)
        entropy = gaussian_entropy(log_std, mean.shape[:-1])

        with torch.no_grad():
            kl_mean = gaussian_kl(batch.old_mean, batch.old_std, mean, std).mean()
            if self.distributed is not None:
                kl_mean = self.distributed.mean(kl_mean)  # same lr on every rank
        if cfg.schedule == "adaptive" and cfg.desired_kl > 0:
            self._adapt_learning_rate(kl_mean)

        ratio = torch.exp(log_prob - batch.old_log_prob)
        surrogate = -advantage * ratio
        surrogate_clipped = -advantage * ratio.clamp(1.0 - cfg.clip_param, 1.0 + cfg.clip_param)
        surrogate_loss = torch.max(surrogate, surrogate_clipped).mean()

        if cfg.use_clipped_value_loss:
            v_clipped = batch.values + (values - batch.values).clamp(-cfg.clip_param, cfg.clip_param)
            per_critic = torch.max((values - batch.returns).square(), (v_clipped - batch.returns).square())
        else:
            per_critic = (values - batch.returns).square()
        value_losses = per_critic.mean(0)  # (K,)
        value_loss = value_losses.sum()

        loss = surrogate_loss + cfg.value_loss_coef * value_loss - cfg.entropy_coef * entropy.mean()

        if self.l2c2.enabled:
            L_smooth, D_pi, D_V = l2c2_distances(
                mean, mean_bar, values, values_bar, ~batch.dones, self.l2c2.lambda_pi, self.l2c2.lambda_V
            )
            loss = loss + L_smooth
            acc("L_smooth", L_smooth)
            acc("L_smooth_pi", D_pi)
            acc("L_smooth_V", D_V)

        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.distributed is not None:
            self.distributed.average_gradients(ac.parameters())
        nn.utils.clip_grad_norm_(ac.actor.parameters(), cfg.max_grad_norm)
        nn.utils.clip_grad_norm_(ac.critics.parameters(), cfg.max_grad_norm)
        self.optimizer.step()

        acc("surrogate", surrogate_loss)
        acc("value", value_loss)
        for name, vl in zip(ac.critic_names, value_losses, strict=True):
            acc(f"value_{name}", vl)
        acc("entropy", entropy.mean())
        acc("kl", kl_mean)

        if self.estimator is not None:
            est = self.estimator.loss(
                self.estimator_input(batch.history),
                ac.normalize(a_key, batch.next_obs[a_key]),
                batch.obs[self.estimator_target_key],
                ~batch.dones,
            )
            self.estimator_optimizer.zero_grad(set_to_none=True)
            est["estimator"].backward()
            if self.distributed is not None:
                self.distributed.average_gradients(self.estimator.parameters())
            nn.utils.clip_grad_norm_(self.estimator.parameters(), self.estimator_cfg.max_grad_norm)
            self.estimator_optimizer.step()
            for k, v in est.items():
                acc(k, v)

    # ----------------------------------------------------------------------------------- checkpointing
    def state_dict(self) -> dict:
        opt = self.optimizer.state_dict()
        # portable either way (lr_on_device or not, CPU or GPU): float rates, the step counts on the CPU
        # (a fused Adam moves them to the parameters' device when it loads them); new dicts, not the
        # optimizer's live state
        opt["param_groups"] = [dict(g, lr=float(g["lr"])) for g in opt["param_groups"]]
        opt["state"] = {
            k: {n: (t.cpu() if n == "step" else t) for n, t in v.items()} for k, v in opt["state"].items()
        }
        sd = {
            "actor_critic": self.actor_critic.state_dict(),
            "optimizer": opt,
            "learning_rate": self.learning_rate,
        }
        if self.estimator is not None:
            sd["estimator"] = self.estimator.state_dict()
            sd["estimator_optimizer"] = self.estimator_optimizer.state_dict()
        return sd

    def load_state_dict(self, sd: dict, load_optimizer: bool = True) -> None:
        self.actor_critic.load_state_dict(sd["actor_critic"])
        if self.estimator is not None:
            if "estimator" not in sd:
                raise KeyError("PPO.load_state_dict: the estimator is enabled but the checkpoint has none")
            self.estimator.load_state_dict(sd["estimator"])
        if load_optimizer:
            opt = dict(sd["optimizer"])
            # load_state_dict takes every group option from the saved groups, "fused" too: say this
            # optimizer's own, else a fused step would silently run unfused
            fused = True if self.cfg.lr_on_device else None
            mine = {"fused": fused, "foreach": None, "capturable": self._graphable}
            opt["param_groups"] = [dict(g, **mine) for g in opt["param_groups"]]
            self.optimizer.load_state_dict(opt)
            self.learning_rate = sd["learning_rate"]  # and the groups read self._lr again
            if self.estimator is not None:
                est = dict(sd["estimator_optimizer"])
                est["param_groups"] = [dict(g, capturable=self._graphable) for g in est["param_groups"]]
                self.estimator_optimizer.load_state_dict(est)
        # new optimizer state tensors: a captured step would still write the old ones
        self._graph, self._graph_sums = None, {}
