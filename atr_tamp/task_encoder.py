"""The relational task encoder ``phi`` and the value head ``V`` of the ATR task sampler.

:class:`TaskEncoder` reads batches of task vectors (:class:`~atr_tamp.scene_graph.
TaskVectorLayout`) and decodes the fixed layout inside torch, with tensor operations
over the whole batch, so that a sampler can score hundreds of candidate tasks at once.
Following the paper (Sec. "Learning Compact Task Embeddings"):

* the vertex encoder ``phi_o`` is one 16-D FC layer on each object's features: its
  type one-hot, its size (scaled by ``1 / SIZE_SCALE``) and its workspace-fact one-hot
  (none, ``inworkspace``, ``beyondworkspace``);
* the edge encoder ``phi_e`` is one 16-D FC layer on the relation one-hot
  (``on``, ``under``, ``nextto`` and ``self``);
* the relational merge ``g`` is one 64-D FC layer on ``[phi_o(a), phi_e(r), phi_o(b)]``
  for every edge ``(r, a, b)`` of the scene, and the scene's encoding is the sum over
  edges. Every present object also has a ``self`` edge ``(self, a, a)``: it makes
  each object count even in a scene without relations, and makes the empty slots of
  the fixed layout contribute nothing;
* each skill context ``(k, i, j)`` is encoded as ``[phi_k(k), phi_o(i), phi_o(j),
  rho(i), rho(j)]``, with ``phi_k`` a 16-D skill embedding (code 0 is padding) and
  ``rho(o)`` the sum of the merge outputs over the edges that touch ``o``. ``rho`` is
  an addition to the paper's design: without it the targets' encodings say what
  ``i`` and ``j`` are but not how they relate to the scene (what rests on ``i``, what
  ``j`` is under), and applicability hinges on exactly that;
* the environment context (camera position and target relative to the defaults,
  point noise; each divided by ``ENV_SCALE``) goes through one 16-D FC layer;
* the three parts are concatenated and projected by one FC layer to the task
  embedding ``phi(w)`` (``embedding_dim``, 64).

The value head ``V`` is two FC layers on ``phi(w)`` followed by a sigmoid: the
estimated success probability of the current policy on ``w``. :meth:`TaskEncoder.
fit_step` trains ``phi`` and ``V`` jointly by mean squared error on the binary reward.
Every layer is followed by a ReLU except ``V``'s output. The encoder has no
randomness of its own, so ``torch.manual_seed`` before construction fixes everything.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from atr_tamp.scene_graph import EnvironmentContext, TaskVectorLayout
from atr_tamp.vocabulary import OBJECT_TYPES, RELATIONS, WORKSPACE_FACTS

#: Object sizes are divided by this before they enter the vertex encoder, metres.
SIZE_SCALE = 0.25
#: Environment entries (offsets from the default camera pose, then the noise) are
#: divided by these before they enter the environment encoder.
ENV_SCALE = (0.1, 0.1, 0.1, 0.05, 0.05, 0.05, 0.005)
#: Edge types seen by the edge encoder: the scene relations, then ``self``.
EDGE_TYPES: tuple[str, ...] = (*RELATIONS, "self")
#: Number of per-object features: type one-hot, size (3), workspace one-hot.
VERTEX_FEATURES = len(OBJECT_TYPES) + 3 + len(WORKSPACE_FACTS) + 1


@dataclass
class EncoderConfig:
    """Layer widths of :class:`TaskEncoder` (the paper's values are the defaults)."""

    vertex_dim: int = 16
    """Width of the vertex encoder phi_o."""
    edge_dim: int = 16
    """Width of the edge encoder phi_e."""
    relation_dim: int = 64
    """Width of the relational merge layer over [phi_o(a), phi_e(r), phi_o(b)]."""
    skill_dim: int = 16
    """Width of the skill-index embedding phi_k."""
    env_dim: int = 16
    """Width of the environment-context layer."""
    embedding_dim: int = 64
    """Width of the task embedding phi(w)."""
    value_hidden: int = 64
    """Width of the value head's hidden layer."""


class TaskEncoder(nn.Module):
    """The task encoder ``phi`` and the value head ``V`` over batches of task vectors."""

    def __init__(
        self, layout: TaskVectorLayout | None = None, config: EncoderConfig | None = None
    ) -> None:
        super().__init__()
        self.layout = TaskVectorLayout() if layout is None else layout
        self.config = EncoderConfig() if config is None else config
        cfg, n = self.config, self.layout.max_objects
        self.vertex = nn.Linear(VERTEX_FEATURES, cfg.vertex_dim)
        self.edge = nn.Linear(len(EDGE_TYPES), cfg.edge_dim)
        self.merge = nn.Linear(2 * cfg.vertex_dim + cfg.edge_dim, cfg.relation_dim)
        self.skill = nn.Embedding(len(self.layout.skills) + 1, cfg.skill_dim)
        self.env = nn.Linear(EnvironmentContext.LENGTH, cfg.env_dim)
        context_dim = cfg.skill_dim + 2 * cfg.vertex_dim + 2 * cfg.relation_dim
        self.project = nn.Linear(
            cfg.relation_dim + self.layout.max_skill_contexts * context_dim + cfg.env_dim,
            cfg.embedding_dim,
        )
        self.value_head = nn.Sequential(
            nn.Linear(cfg.embedding_dim, cfg.value_hidden),
            nn.ReLU(),
            nn.Linear(cfg.value_hidden, 1),
        )
        ranges = self.layout.ranges()
        self._ranges = ranges
        self.register_buffer("_slots", torch.arange(n), persistent=False)
        env_default = torch.as_tensor(EnvironmentContext().to_vector(), dtype=torch.float32)
        env_default[-1] = 0.0
        self.register_buffer("_env_default", env_default, persistent=False)
        self.register_buffer(
            "_env_scale", torch.as_tensor(ENV_SCALE, dtype=torch.float32), persistent=False
        )

    # -- decoding ----------------------------------------------------------------------

    def _as_tensor(self, vectors: torch.Tensor | np.ndarray) -> torch.Tensor:
        tensor = torch.as_tensor(vectors, dtype=torch.float32, device=self._slots.device)
        if tensor.dim() == 1:
            tensor = tensor.unsqueeze(0)
        if tensor.dim() != 2 or tensor.shape[1] != self.layout.length:
            raise ValueError(
                f"task vectors must have shape (batch, {self.layout.length}) for this layout, "
                f"got {tuple(tensor.shape)}"
            )
        return tensor

    def _vertex_features(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Return the per-slot features (B, N, F) and the presence mask (B, N)."""
        r = self._ranges
        presence = x[:, r["presence"]]
        types = x[:, r["type"]].round().long().clamp(0, len(OBJECT_TYPES) - 1)
        sizes = x[:, r["size"]].reshape(x.shape[0], -1, 3) / SIZE_SCALE
        workspace = x[:, r["workspace"]].round().long().clamp(0, len(WORKSPACE_FACTS))
        features = torch.cat(
            [
                nn.functional.one_hot(types, len(OBJECT_TYPES)).float(),
                sizes,
                nn.functional.one_hot(workspace, len(WORKSPACE_FACTS) + 1).float(),
            ],
            dim=-1,
        )
        return features * presence.unsqueeze(-1), presence

    def _relations(self, x: torch.Tensor, presence: torch.Tensor) -> dict[str, torch.Tensor]:
        """Return the relation indicators ``[b, a, c]`` (B, N, N) between present objects."""
        r, slots = self._ranges, self._slots
        both = presence.unsqueeze(2) * presence.unsqueeze(1)
        adjacency = {}
        for relation in ("on", "under"):
            target = x[:, r[relation]].round().long()  # slot + 1, or 0
            adjacency[relation] = (target.unsqueeze(-1) == slots + 1).float() * both
        mask = x[:, r["nextto"]].round().long()
        adjacency["nextto"] = ((mask.unsqueeze(-1) >> slots) & 1).float() * both
        return adjacency

    # -- the network -------------------------------------------------------------------

    def embed(self, vectors: torch.Tensor | np.ndarray) -> torch.Tensor:
        """Return the task embeddings ``phi(w)``, shape ``(batch, embedding_dim)``."""
        x = self._as_tensor(vectors)
        batch, n = x.shape[0], self.layout.max_objects
        features, presence = self._vertex_features(x)
        vertices = torch.relu(self.vertex(features)) * presence.unsqueeze(-1)  # (B, N, Dv)

        # The merge layer is linear in [phi_o(a), phi_e(r), phi_o(b)], so its
        # pre-activation splits into a part per argument; computing those once per
        # object and broadcasting them is far cheaper than a layer call per edge.
        dv, de = self.config.vertex_dim, self.config.edge_dim
        weight = self.merge.weight
        edge_codes = torch.relu(self.edge(torch.eye(len(EDGE_TYPES), device=x.device)))
        part_a = vertices @ weight[:, :dv].T  # (B, N, R)
        part_r = edge_codes @ weight[:, dv : dv + de].T + self.merge.bias  # (T, R)
        part_b = vertices @ weight[:, dv + de :].T  # (B, N, R)
        adjacency = self._relations(x, presence)
        # An object has at most one on and one under target: one (B, N, R) term each.
        outgoing = torch.relu(part_a + part_r[EDGE_TYPES.index("self")] + part_b)
        outgoing = outgoing * presence.unsqueeze(-1)
        incoming = torch.zeros_like(outgoing)
        for relation in ("on", "under"):
            edges = adjacency[relation]
            merged = torch.relu(
                part_a + part_r[EDGE_TYPES.index(relation)] + edges @ part_b
            ) * edges.sum(-1, keepdim=True)
            outgoing = outgoing + merged
            incoming = incoming + edges.transpose(1, 2) @ merged
        edges = adjacency["nextto"]
        merged = torch.relu(
            part_a[:, :, None] + part_r[EDGE_TYPES.index("nextto")] + part_b[:, None]
        ) * edges.unsqueeze(-1)  # (B, N, N, R)
        outgoing = outgoing + merged.sum(2)
        incoming = incoming + merged.sum(1)
        scene = outgoing.sum(1)  # (B, R): the sum over all edges
        # rho(o): merge outputs over the edges that touch o (its self edge counted once).
        touching = outgoing + incoming  # (B, N, R)

        parts = [scene]
        start = self._ranges["skill_contexts"].start
        for number in range(self.layout.max_skill_contexts):
            offset = start + 3 * number
            code = x[:, offset].round().long().clamp(0, len(self.layout.skills))
            targets = x[:, offset + 1 : offset + 3].round().long().clamp(0, n - 1)  # (B, 2)
            real = (code > 0).float().unsqueeze(-1)
            index = targets.unsqueeze(-1)
            target_vertices = vertices.gather(1, index.expand(-1, -1, vertices.shape[-1]))
            target_touching = touching.gather(1, index.expand(-1, -1, touching.shape[-1]))
            parts += [
                self.skill(code),
                target_vertices.reshape(batch, -1) * real,
                target_touching.reshape(batch, -1) * real,
            ]
        env = (x[:, self._ranges["environment"]] - self._env_default) / self._env_scale
        parts.append(torch.relu(self.env(env)))
        return torch.relu(self.project(torch.cat(parts, dim=-1)))

    def value_of(self, embeddings: torch.Tensor) -> torch.Tensor:
        """Return ``V`` on embeddings: success probabilities in (0, 1), shape ``(batch,)``."""
        return torch.sigmoid(self.value_head(embeddings)).squeeze(-1)

    def forward(self, vectors: torch.Tensor | np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """Return ``(phi(w), V(phi(w)))`` for a batch of task vectors."""
        embeddings = self.embed(vectors)
        return embeddings, self.value_of(embeddings)

    @torch.no_grad()
    def predict(self, vectors: torch.Tensor | np.ndarray) -> np.ndarray:
        """Return ``V(phi(w))`` for a batch of task vectors as a numpy array."""
        return self(vectors)[1].cpu().numpy()

    def fit_step(
        self,
        vectors: torch.Tensor | np.ndarray,
        rewards: torch.Tensor | np.ndarray,
        optimizer: torch.optim.Optimizer,
    ) -> float:
        """Take one gradient step on the MSE between ``V(phi(w))`` and the binary reward.

        Args:
            vectors: Task vectors, shape ``(batch, length)``.
            rewards: The rewards in {0, 1}, shape ``(batch,)``.
            optimizer: An optimizer over this module's parameters.

        Returns:
            The loss before the step.
        """
        self.train()
        _, values = self(vectors)
        targets = torch.as_tensor(rewards, dtype=torch.float32, device=values.device).reshape(-1)
        if targets.shape != values.shape:
            raise ValueError(f"{values.shape[0]} task vectors but {targets.shape[0]} rewards")
        loss = nn.functional.mse_loss(values, targets)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        return float(loss.detach())
