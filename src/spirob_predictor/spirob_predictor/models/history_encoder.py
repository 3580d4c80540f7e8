"""History encoder and condition encoder E_c (eq. 8).

Shapes: q_hist [B, L, n] = q_{t-L+1..t}, u_hist [B, L, 2] = u_{t-L..t-1} (u_hist[:, j] led to
q_hist[:, j]), u_now [B, 2] = u_t, q_phys [B, n] = the structural reference q_phys_{t+1}.
"""
from __future__ import annotations

import torch
from torch import nn

from ..data.normalizer import Normalizer


class HistoryEncoder(nn.Module):
    """GRU over per-step features [q_j, q_j - q_{j-1}, u_j] (normalized); returns the top
    layer's last hidden state [B, hidden]. The first difference of a sequence is zero.

    ``forward`` encodes a window from a zero state (the paper's windowed encoder, L GRU steps
    per transition). ``initial_state`` + ``step`` are the streaming form: the state after a
    window, then one GRU step per appended sample; after j steps it equals ``forward`` over the
    L + j samples (test_predictor_sampler.py). ``sequence`` gives the code after every prefix
    of a sequence in one call (stage 1 of a streaming model)."""

    def __init__(self, n_joints: int, hidden: int, layers: int) -> None:
        super().__init__()
        self.gru = nn.GRU(2 * n_joints + 2, hidden, num_layers=layers, batch_first=True)

    @staticmethod
    def features(q_hist: torch.Tensor, u_hist: torch.Tensor, norm: Normalizer) -> torch.Tensor:
        diff = torch.cat([torch.zeros_like(q_hist[:, :1]), q_hist[:, 1:] - q_hist[:, :-1]], 1)
        diff = (diff - norm.delta_mean) / norm.delta_std
        return torch.cat([norm.normalize_q(q_hist), diff, norm.normalize_u(u_hist)], -1)

    def forward(self, q_hist: torch.Tensor, u_hist: torch.Tensor, norm: Normalizer) -> torch.Tensor:
        return self.gru(self.features(q_hist, u_hist, norm))[1][-1]

    def sequence(self, q_seq: torch.Tensor, u_seq: torch.Tensor, norm: Normalizer) -> torch.Tensor:
        """[B, T, hidden]: entry j is ``forward`` over the first j + 1 samples (the GRU is causal)."""
        return self.gru(self.features(q_seq, u_seq, norm))[0]

    def initial_state(self, q_hist: torch.Tensor, u_hist: torch.Tensor, norm: Normalizer) -> torch.Tensor:
        """The GRU state [layers, B, hidden] after the window; its last layer is ``forward``'s code."""
        return self.gru(self.features(q_hist, u_hist, norm))[1]

    def step(self, state: torch.Tensor, q_new: torch.Tensor, q_prev: torch.Tensor, u: torch.Tensor,
             norm: Normalizer) -> torch.Tensor:
        """The state after appending sample q_new [B, n] (reached from q_prev under u [B, 2])."""
        diff = (q_new - q_prev - norm.delta_mean) / norm.delta_std
        x = torch.cat([norm.normalize_q(q_new), diff, norm.normalize_u(u)], -1)
        return self.gru(x[:, None], state)[1]


class ConditionEncoder(nn.Module):
    """c_t = E_c(history code, u_t, q_phys_{t+1}). The physics reference enters as its
    normalized increment (q_phys - q_t - mu_Delta) / sigma_Delta, the target's own scale;
    ``use_physics=False`` drops it (the "without physics" ablation)."""

    def __init__(self, n_joints: int, history_dim: int, hidden: int, cond_dim: int, use_physics: bool,
                 layers: int = 2) -> None:
        super().__init__()
        self.use_physics = use_physics
        in_dim = history_dim + 2 + (n_joints if use_physics else 0)
        widths = [in_dim] + [hidden] * layers
        mods: list[nn.Module] = []
        for a, b in zip(widths[:-1], widths[1:]):
            mods += [nn.Linear(a, b), nn.SiLU()]
        self.mlp = nn.Sequential(*mods, nn.Linear(widths[-1], cond_dim))

    def forward(self, history: torch.Tensor, q_t: torch.Tensor, u_now: torch.Tensor, q_phys: torch.Tensor | None,
                norm: Normalizer) -> torch.Tensor:
        parts = [history, norm.normalize_u(u_now)]
        if self.use_physics:
            if q_phys is None:
                raise ValueError("this model conditions on the physics reference: q_phys is required")
            parts.append(norm.delta_to_z(q_phys - q_t))
        return self.mlp(torch.cat(parts, -1))
