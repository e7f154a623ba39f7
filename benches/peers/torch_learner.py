"""PyTorch CPU peer of pbrsc's learner: rsl_rl's actor-critic and one PPO gradient step.

The model and the step are rsl_rl 1.x's (`actor_critic.py`, `ppo.py`) with the
study's figures: actor and critic [256, 256, 256] ELU, 38 observations, 10
actions, a scalar std initialised to 1.0; one step is the forward of both
networks, the adaptive-KL learning-rate update, the clipped surrogate, the
clipped value loss, the entropy bonus, backward, the global grad-norm clip
and Adam (weight decay 1e-5, as the study's ppo.py). pbrsc's side is
`Learner::gradient_step` (benches/learner.rs), the same work.
"""

import torch
from torch import nn

from timing import median_time

OBS, ACTIONS, HIDDEN = 38, 10, [256, 256, 256]
UPDATE_ROWS, FORWARD_ROWS = 24_576, 4_096
CLIP, VALUE_COEF, ENTROPY_COEF, MAX_GRAD_NORM, DESIRED_KL = 0.2, 1.0, 0.01, 1.0, 0.01


def mlp(out):
    layers, width = [], OBS
    for h in HIDDEN:
        layers += [nn.Linear(width, h), nn.ELU()]
        width = h
    layers.append(nn.Linear(width, out))
    return nn.Sequential(*layers)


class ActorCritic(nn.Module):
    def __init__(self):
        super().__init__()
        self.actor = mlp(ACTIONS)
        self.critic = mlp(1)
        self.std = nn.Parameter(torch.ones(ACTIONS))


class Ppo:
    def __init__(self, model):
        self.model = model
        self.lr = 1e-3
        self.optimizer = torch.optim.Adam(model.parameters(), lr=self.lr, weight_decay=1e-5)

    def gradient_step(self, b):
        """One minibatch step, as rsl_rl's `PPO.update` loop body."""
        mean = self.model.actor(b["obs"])
        std = mean * 0.0 + self.model.std
        dist = torch.distributions.Normal(mean, std)
        log_prob = dist.log_prob(b["actions"]).sum(dim=-1)
        value = self.model.critic(b["obs"]).squeeze(-1)
        entropy = dist.entropy().sum(dim=-1)
        with torch.inference_mode():
            kl = torch.sum(
                torch.log(std / b["old_std"] + 1.0e-5)
                + (b["old_std"].square() + (b["old_mean"] - mean).square()) / (2.0 * std.square())
                - 0.5,
                dim=-1,
            ).mean()
            if kl > DESIRED_KL * 2.0:
                self.lr = max(1e-5, self.lr / 1.5)
            elif 0.0 < kl < DESIRED_KL / 2.0:
                self.lr = min(1e-2, self.lr * 1.5)
            for group in self.optimizer.param_groups:
                group["lr"] = self.lr
        ratio = torch.exp(log_prob - b["old_log_prob"])
        surrogate = -b["advantages"] * ratio
        surrogate_clipped = -b["advantages"] * torch.clamp(ratio, 1.0 - CLIP, 1.0 + CLIP)
        surrogate_loss = torch.max(surrogate, surrogate_clipped).mean()
        value_clipped = b["old_values"] + (value - b["old_values"]).clamp(-CLIP, CLIP)
        value_loss = torch.max(
            (value - b["returns"]).square(), (value_clipped - b["returns"]).square()
        ).mean()
        loss = surrogate_loss + VALUE_COEF * value_loss - ENTROPY_COEF * entropy.mean()
        self.optimizer.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(self.model.parameters(), MAX_GRAD_NORM)
        self.optimizer.step()


def minibatch(model, rows, generator):
    """Plausible rollout data, drawn as benches/learner.rs draws its own."""

    def draw(shape, scale):
        return (torch.rand(shape, generator=generator) * 2.0 - 1.0) * scale

    obs = draw((rows, OBS), 1.0)
    with torch.no_grad():
        mean = model.actor(obs)
    noise = draw((rows, ACTIONS), 1.0)
    return {
        "obs": obs,
        "actions": mean + noise,
        "old_log_prob": -0.5 * noise.square().sum(-1) - 9.19,
        "old_mean": mean,
        "old_std": model.std.detach().clone().expand(rows, ACTIONS),
        "advantages": draw(rows, 1.5),
        "returns": draw(rows, 2.0),
        "old_values": draw(rows, 2.0),
    }


def measure(threads):
    """(update seconds on UPDATE_ROWS, forward seconds on FORWARD_ROWS)."""
    torch.set_num_threads(threads)
    generator = torch.Generator().manual_seed(1)
    torch.manual_seed(0)
    model = ActorCritic()
    batch = minibatch(model, UPDATE_ROWS, generator)
    ppo = Ppo(model)
    update = median_time(lambda: ppo.gradient_step(batch), samples=7)
    obs = batch["obs"][:FORWARD_ROWS].contiguous()

    def forward():
        with torch.inference_mode():
            model.actor(obs)

    return update, median_time(forward, samples=15)
