"""The point-cloud policy ``pi_k(a | s, c)`` of one skill: a PointNet-style network.

It reads the observation of :class:`~atr_tamp.sim.env.SkillEnv` (``points``,
``mask``, ``targets``, ``scene``) and returns a Gaussian over the skill's 6-D action
``(p_i, p_j)``:

* **per-object encoding**: a shared per-point MLP on every point of an object's cloud
  (its offset from the object's centroid, and the centroid itself, so that the network
  sees shape and position), max-pooled over the object's points;
* each object's feature is concatenated with a 2-bit marker (is target ``i`` / is
  target ``j``) and its presence bit and passed through an object MLP;
* **set pooling**: a max over the present objects gives the scene feature;
* the head MLP reads the scene feature, the two targets' features and (optionally) the
  task vector ``scene`` of the perceived scene, and outputs a mean and a log standard
  deviation per action dimension.

The Gaussian lives in normalised action units ``u in [-1, 1]`` (``a = mid + half * u``
with the skill's ``Skill.bounds``): the mean is squashed
into the bounds with ``tanh`` and the log standard deviation is clamped to
``[min_log_std, max_log_std]``. With any ``PolicyConfig.action_frame`` but ``"world"``
the Gaussian is over offsets in frames of the targets' clouds (see
:meth:`PointCloudPolicy.transforms`), mapped into the skill's world-axis offsets to act.
Sampled actions are clipped into the bounds. Following
the paper, the policy is trained by maximising the log-likelihood of successful
``(s, a)`` pairs (:meth:`PointCloudPolicy.log_prob`).

Checkpoints (:meth:`PointCloudPolicy.save`, :func:`load_policy`) record the skill, its
action bounds, the observation layout (points per object, maximum number of objects),
the task-vector layout (its length and the skill codes it encodes skill contexts with)
and the package version; loading a mismatched one raises :class:`CheckpointMismatch`
naming what differs. A policy observes through the task-vector layout it was trained
with (:attr:`PointCloudPolicy.layout`), so registering another skill, which renumbers
the registry's skill codes, changes nothing a trained policy sees.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from atr_tamp.checkpoints import CheckpointError, load_checkpoint, save_checkpoint
from atr_tamp.scene_graph import TaskVectorLayout
from atr_tamp.skill import ActionBounds
from atr_tamp.vocabulary import MAX_OBJECTS

#: Length of a skill's action: two 3-D end-effector positions.
ACTION_DIM = 6
#: Task-vector entries are divided by this before they enter the network.
SCENE_SCALE = 10.0
#: The values of ``PolicyConfig.action_frame``.
ACTION_FRAMES = ("world", "objects", "handle", "behind", "beside", "corner", "targets", "push",
                 "edge")
#: The values of ``PolicyConfig.heights``.
HEIGHT_FRAMES = ("reference", "support", "level", "ceiling")
#: The values of ``PointCloudPolicy.winner_search``.
WINNER_SEARCHES = ("float32", "bfloat16")
#: Share of a footprint's extent, about its middle, that ``"support"`` reads j's support
#: surface from (a container's walls lie outside it, its floor inside).
SUPPORT_REGION = 0.5
#: The wider share whose lowest point stands in for the support when nothing was seen in
#: ``SUPPORT_REGION``.
SUPPORT_FALLBACK_REGION = 0.9
#: Headings tried when fitting the smallest rectangle around a cloud's footprint.
RECTANGLE_HEADINGS = 36
#: Headings over 90 degrees that the ``"handle"`` frame's L fit tries.
HOOK_HEADINGS = 90
#: Narrowest band along a rectangle's edge whose points count as on it, m (a hook's
#: bars are at least this wide; perception's ``EDGE_BAND``).
HOOK_BAND = 0.012
#: Format of the checkpoint dictionary; bump when its keys change. Format 2 added the
#: skill codes (``skills``) and the action bounds to the metadata.
CHECKPOINT_FORMAT = 2


class CheckpointMismatch(CheckpointError):
    """A policy checkpoint that does not fit the skill or observation it is loaded for."""


@dataclass
class PolicyConfig:
    """Layer widths and output limits of :class:`PointCloudPolicy`."""

    point_widths: tuple[int, ...] = (64, 128)
    """Widths of the shared per-point MLP; the last is the per-object feature size."""
    object_width: int = 128
    """Width of the object MLP on [object feature, is-i, is-j, present]."""
    scene_width: int = 64
    """Width of the layer on the task vector; 0 leaves the task vector out."""
    head_widths: tuple[int, ...] = (256, 128)
    """Widths of the head MLP before the mean and log-std outputs."""
    min_log_std: float = -4.0
    """Lower clamp of the log standard deviation, in normalised action units."""
    max_log_std: float = 0.0
    """Upper clamp of the log standard deviation, in normalised action units."""
    action_frame: str = "world"
    """How the Gaussian's horizontal offsets are oriented: ``"world"`` (the paper's offsets along
    the robot base's axes) or ``"objects"``: p_i's x axis points from the robot base to
    target i and p_j's along the principal horizontal axis of j's cloud, toward its denser
    end (a hook's head). Predicting in these frames makes an action that serves every pose
    of the objects one constant: measured on 20 feasible pull-with tasks, the scripted
    actions' mean succeeds on 0.85 as a constant in these frames and on none in the world
    frame. ``"handle"`` (for pull-with): p_i's ``"objects"`` axes; p_j's from the L fitted
    to j's footprint as perception fits a hook, x along the handle toward the head, the
    origin on the handle's line at the middle of the L's bounding box, so that the middle of
    the bounds grips the handle rather than the air inside the L (measured on 40 generated
    tasks: the untrained policy succeeds on 0.68 in this frame, on none in ``"objects"``).
    ``"behind"``: the ``"handle"`` axes with p_i's origin moved from i's middle out along
    its x axis to the far edge of i's cloud, and p_j's moved by the same depth along the
    handle away from the head, so that where the head goes down beyond i and how far
    from i the hook is gripped do not depend on i's depth (measured on the scripted
    actions of 60 single-step problems: p_i's x is 0.129 m for the container and 0.079
    for boxes in ``"handle"``, 0.035 and 0.038 here).
    ``"beside"`` (for place-nextto) keeps p_i's frame and puts p_j's on the side of j that
    faces i, its origin where i's footprint touches j's (see
    :meth:`PointCloudPolicy.transforms`), so that releasing i beside j is one constant
    whatever the objects' sizes and poses. ``"corner"`` moves that origin along j's side to
    its end nearer i, where i's side lines up with it: beside a rack, i then stands by a
    leg, clear of the opening a later push-under goes through (measured in the closed loop:
    unstack_and_store reaches its goal on 18 of 20 seeds with the ``"beside"`` checkpoint's
    actions moved there, on 12 as they are). ``"targets"`` (for push-under): p_i's x axis
    points from target i to target j, p_j's from j to i (cloud centroids); measured on 30
    feasible push-under tasks, the scripted actions' mean succeeds on 0.50 as a constant in
    these frames, on 0.03 in the world frame. ``"push"``: the ``"targets"`` axes with p_i's
    origin on i's back face (half its cloud's extent behind its middle, away from j), so
    that where a push starts behind i does not depend on i's size (a container is four times
    as deep as a box); as a constant, 0.60 of the same 30 tasks. ``"edge"``: the ``"push"``
    frame with p_j's origin moved from j's middle to the edge of j's cloud that faces i,
    along the same axis, so that how deep a push ends does not depend on j's size. A
    deviation from the paper; heights stay as they are."""
    heights: str = "reference"
    """What the Gaussian's two heights are measured from. ``"reference"`` (the paper's):
    each target's reference point, as the primitives take them. ``"support"`` (for
    place-onto): p_i's height from the top of i's cloud, and p_j's as the height of i's
    bottom above j's support surface when the grasp point is at p_j, given where p_i
    grips i. j's support is the mean height of j's cloud over the middle of its
    footprint: a box's or a rack's top, a container's floor. Releasing i just above any
    support is then one constant: a policy measuring from the references learns one
    release height for all, and over a container it releases at the rim (measured in
    ``salt_in_container``: the salt dropped 9 cm to the container's floor and tipped).
    The map from p_j's height to the world's adds p_i's, a shear, so the density needs
    no Jacobian for it. ``"level"`` (for push-under): p_i's height from i's reference,
    p_j's as the rise of the grasp point from p_i to p_j (the clouds' middles stand in
    for the references), so that a level push is 0 whatever the two objects' heights:
    measured on 60 generated tasks, the scripted pushes' p_j heights spread 1.3 cm
    (standard deviation) from j's reference and not at all as a rise. ``"ceiling"``
    (for push-under): p_j's height as in ``"level"``, p_i's from the highest the hand
    pushes i at without tipping it or slipping over it (see :func:`push_ceiling`): a
    box pushed higher than about ``TIP_RATIO`` of its half depths above its bottom tips
    (measured on 44 generated box pushes, the scripted heights spread 6 mm from i's
    middle and 2 mm from the ceiling; the ``"level"`` policy learned one height for
    tall boxes whatever their depth and tipped the sugar of ``unstack_and_store``). A
    run with it learned the sugar's height, but ``unstack_and_store`` did not gain
    (``docs/benchmarks.md``), so no recipe uses it. Deviations from the paper."""
    components: int = 1
    """Gaussians in the action head: 1 is the paper's single Gaussian; more make it a
    mixture whose weights the head also predicts. A deviation for skills whose successful
    actions form separate clusters: place-nextto's scripted actions put i on whichever
    side of j has room, and a single Gaussian fitted to them lets go on j itself."""
    initial_action: tuple[float, ...] = ()
    """Mean action of the untrained policy (p_i xyz, p_j xyz), metres in the action
    frame and heights; empty, the middle of the skill's bounds. A designer's starting
    guess (grip just below the top of i, release just above j's support), not an aid:
    it reads nothing of any task. Where the middle of the bounds is no action at all
    (``"support"`` heights: it grips i 3 cm above its top), exploring from it at
    ``initial_std`` finds no success to learn from."""
    initial_std: float | tuple[float, ...] = 0.01
    """Standard deviation of the untrained policy, metres: one value for every action
    dimension, or six (p_i xyz, p_j xyz), e.g. wider horizontally than in height.

    The bias of the log-std output is set per dimension from the skill's bounds. A
    physical scale, not a share of the bounds: the bounds' half widths run from 6 to
    35 cm, and a shared normalised std wide enough to explore the narrow ones scatters
    the wide ones. Measured on 30 feasible place-onto tasks, the untrained policy
    succeeds with its mean action on 0.85; sampling, on 0.47 at 1 cm, 0.07 at 2 cm,
    0.03 at a fifth of every half width and 0.00 at half of it."""


def _mlp(widths: Sequence[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(widths[:-1], widths[1:], strict=True):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers)


def _last_axis_argmax(values: torch.Tensor) -> torch.Tensor:
    """Return the index of each row's maximum along the last axis (the first, on ties).

    A float32 CPU tensor goes through numpy, whose argmax runs in SIMD registers: for the
    winner search's (590, 128, 128) scores it took 4 ms against 13.5 for ``torch.max``
    with indices (one core, AVX2), with the same indices.
    """
    if values.device.type == "cpu" and values.dtype == torch.float32:
        return torch.from_numpy(values.numpy().argmax(axis=-1))
    return values.argmax(dim=-1)


def _package_version() -> str:
    from atr_tamp import __version__

    return __version__


ObservationBatch = Mapping[str, torch.Tensor]
"""A batch of observations as tensors: ``points (B, N, P, 3)``, ``mask (B, N)``,
``targets (B, 2)``, ``scene (B, L)``."""


def batch_observations(observations: Sequence[Mapping[str, np.ndarray]]) -> dict[str, torch.Tensor]:
    """Return a list of single observations stacked into a tensor batch."""
    return {
        "points": torch.as_tensor(np.stack([o["points"] for o in observations]),
                                  dtype=torch.float32),
        "mask": torch.as_tensor(np.stack([o["mask"] for o in observations]),
                                dtype=torch.float32),
        "targets": torch.as_tensor(np.stack([o["targets"] for o in observations]),
                                   dtype=torch.long),
        "scene": torch.as_tensor(np.stack([o["scene"] for o in observations]),
                                 dtype=torch.float32),
    }


class PointCloudPolicy(nn.Module):
    """The Gaussian point-cloud policy of one skill; see the module docstring.

    Args:
        skill: The skill's name.
        points_per_object: Points in each object's cloud (recorded in checkpoints).
        config: Layer widths; ``None`` means the defaults.
        max_objects: Object slots of the observation.
        layout: The task-vector layout of the observation's ``scene`` (one skill
            context); ``None`` means the registry's.
        bounds: The action bounds; ``None`` means the registered skill's.

    Raises:
        SkillError: If ``bounds`` is None and the skill is not registered.
        ValueError: If the layout does not hold one skill context or lacks the skill.
    """

    def __init__(self, skill: str, points_per_object: int, config: PolicyConfig | None = None,
                 max_objects: int = MAX_OBJECTS, layout: TaskVectorLayout | None = None,
                 bounds: ActionBounds | None = None) -> None:
        super().__init__()
        if bounds is None:
            from atr_tamp.skill import REGISTRY

            bounds = REGISTRY.get(skill).bounds
        layout = TaskVectorLayout(max_skill_contexts=1) if layout is None else layout
        if layout.max_skill_contexts != 1 or skill not in layout.skills:
            raise ValueError(f"a {skill} policy observes a task vector of one skill context "
                             f"with {skill!r} among its skills, got {layout!r}")
        self.skill = skill
        self.bounds = bounds
        self.layout = layout
        self.aids: list[dict[str, Any]] | None = []
        """The aids of the run that trained it (``TrainConfig.aids``), saved with it; None
        for a checkpoint that does not record them."""
        self.points_per_object = int(points_per_object)
        self.max_objects = int(max_objects)
        self.scene_length = layout.length
        self.config = PolicyConfig() if config is None else config
        self.winner_search = "float32"
        """Precision of the pass that finds each feature's winning point when learning
        (see :meth:`_pooled_features`): ``"float32"``, or ``"bfloat16"``, a quarter
        faster a learning step on CPUs with bf16 matrix units and slower on others. A
        setting of the computation, not of the network: checkpoints do not record it."""
        cfg = self.config
        if cfg.action_frame not in ACTION_FRAMES:
            raise ValueError(f"unknown action_frame {cfg.action_frame!r}; known: "
                             f"{', '.join(ACTION_FRAMES)}")
        if cfg.heights not in HEIGHT_FRAMES:
            raise ValueError(f"unknown heights {cfg.heights!r}; known: "
                             f"{', '.join(HEIGHT_FRAMES)}")
        self._low = np.asarray(bounds.low, dtype=np.float64)
        self._high = np.asarray(bounds.high, dtype=np.float64)
        low = torch.tensor(bounds.low, dtype=torch.float32)
        high = torch.tensor(bounds.high, dtype=torch.float32)
        self.register_buffer("action_mid", (low + high) / 2)
        self.register_buffer("action_half", (high - low) / 2)

        self.point_mlp = _mlp((6, *cfg.point_widths))
        feature = cfg.point_widths[-1]
        self.object_mlp = _mlp((feature + 3, cfg.object_width))
        self.scene_mlp = _mlp((self.scene_length, cfg.scene_width)) if cfg.scene_width else None
        head_in = 3 * cfg.object_width + cfg.scene_width
        self.head = _mlp((head_in, *cfg.head_widths))
        if cfg.components < 1:
            raise ValueError(f"components must be at least 1, got {cfg.components}")
        k = cfg.components
        self.mean_out = nn.Linear(cfg.head_widths[-1], ACTION_DIM * k)
        self.log_std_out = nn.Linear(cfg.head_widths[-1], ACTION_DIM * k)
        self.logit_out = nn.Linear(cfg.head_widths[-1], k) if k > 1 else None
        start = self._initial_units()
        with torch.no_grad():
            self.mean_out.weight.mul_(0.1)
            self.mean_out.bias.copy_(start.repeat(k))
            if k > 1:
                # Distinct starting means, or the components would stay one and the same.
                spread = torch.randn(k, ACTION_DIM, generator=torch.Generator().manual_seed(k))
                self.mean_out.bias.copy_((start + 0.2 * spread).flatten())
                self.logit_out.weight.mul_(0.1)
                self.logit_out.bias.zero_()
            self.log_std_out.weight.mul_(0.1)
            self.log_std_out.bias.copy_((self._initial_std() / self.action_half).log().clamp(
                cfg.min_log_std, cfg.max_log_std).repeat(k))

    def _initial_std(self) -> torch.Tensor:
        """Return ``initial_std`` as six standard deviations, metres."""
        std = torch.as_tensor(self.config.initial_std, dtype=torch.float32).flatten()
        if std.numel() not in (1, ACTION_DIM) or not bool((std > 0).all()):
            raise ValueError(f"initial_std must be one positive value or {ACTION_DIM} "
                             f"(p_i xyz, p_j xyz), got {self.config.initial_std}")
        return std.expand(ACTION_DIM)

    def _initial_units(self) -> torch.Tensor:
        """Return the mean output's bias for ``initial_action`` (zeros: the bounds' middle)."""
        initial = self.config.initial_action
        if not initial:
            return torch.zeros(ACTION_DIM)
        if len(initial) != ACTION_DIM:
            raise ValueError(f"initial_action needs {ACTION_DIM} values (p_i xyz, p_j xyz), "
                             f"got {len(initial)}")
        units = self._normalise(torch.tensor(initial, dtype=torch.float32))
        if bool((units.abs() >= 1).any()):
            raise ValueError(f"initial_action {tuple(initial)} is outside the {self.skill} "
                             f"bounds {self.bounds.low} .. {self.bounds.high}")
        return torch.atanh(units)

    # -- the network -------------------------------------------------------------------

    def mixture(self, obs: ObservationBatch) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Return the log weights ``(B, K)``, means and log-stds ``(B, K, 6)``, normalised units."""
        points = obs["points"]  # (B, N, P, 3)
        mask = obs["mask"].to(points.dtype)  # (B, N)
        batch, slots = mask.shape
        # The per-point MLP is most of the network's cost: run it on present objects only
        # (empty slots are zeroed after the object MLP, so they never needed it).
        present = mask > 0
        clouds = points[present]  # (M, P, 3)
        centroid = clouds.mean(dim=1, keepdim=True)  # (M, 1, 3)
        inputs = torch.cat([clouds - centroid, centroid.expand_as(clouds)], dim=-1)
        per_object = points.new_zeros((batch, slots, self.config.point_widths[-1]))
        per_object[present] = self._pooled_features(inputs)  # (B, N, F)

        targets = obs["targets"].long()
        slot = torch.arange(slots, device=points.device)
        is_i = (slot[None, :] == targets[:, :1]).to(points.dtype)
        is_j = (slot[None, :] == targets[:, 1:2]).to(points.dtype)
        objects = self.object_mlp(
            torch.cat([per_object, is_i[..., None], is_j[..., None], mask[..., None]], dim=-1))
        objects = objects * mask[..., None]  # empty slots carry nothing
        # Features are ReLU outputs (>= 0), so zeroed empty slots never win the max.
        pooled = objects.max(dim=1).values  # (B, W)
        rows = torch.arange(batch, device=points.device)
        parts = [pooled, objects[rows, targets[:, 0]], objects[rows, targets[:, 1]]]
        if self.scene_mlp is not None:
            parts.append(self.scene_mlp(obs["scene"] / SCENE_SCALE))
        hidden = self.head(torch.cat(parts, dim=-1))
        k = self.config.components
        mean = torch.tanh(self.mean_out(hidden)).view(batch, k, ACTION_DIM)
        log_std = self.log_std_out(hidden).clamp(
            self.config.min_log_std, self.config.max_log_std).view(batch, k, ACTION_DIM)
        log_weights = (torch.log_softmax(self.logit_out(hidden), dim=-1)
                       if self.logit_out is not None else mean.new_zeros((batch, 1)))
        return log_weights, mean, log_std

    def _pooled_features(self, inputs: torch.Tensor) -> torch.Tensor:
        """Return the per-point MLP's output max-pooled over each cloud ``(M, F)``.

        The value is ``max over points of relu(mlp(point))``. The ReLU comes after the
        max (``max(relu(x)) = relu(max(x))``), and when gradients are wanted the network
        runs twice: once without them over every point, to find which point wins each
        feature, and once with them over the winning points only (a few dozen of a
        cloud's points win all its features). The values are the max-pool's; so are the
        gradients, which a max passes to its winning point alone (some 24 of 128 points
        win an untrained network's 128 features). A 128-sample learning step took 157 ms
        against 222 back-propagating through every point (one core).

        With ``winner_search = "bfloat16"``, that first pass runs in bf16 when gradients
        are wanted: where two points' features differ by less than its rounding (0.8% of
        the winners of random clouds), the nearly-as-high one may win, and the second
        pass computes its value in float32. The learning step took 62 ms against 82
        (AMX tiles, one core, beside a training run); acting stays in float32.
        """
        *body, last, _ = self.point_mlp  # the hidden layers, the last Linear, its ReLU
        hidden_layers = nn.Sequential(*body)
        learning = torch.is_grad_enabled()
        low_precision = learning and self.winner_search == "bfloat16"
        with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16,
                                             enabled=low_precision):
            # (M, F, P): features before points, so the max runs along contiguous memory
            # (along the middle axis it costs more than the network itself). The bias is
            # the same for every point and does not change which one wins. The weight is
            # detached: for a weight that requires gradients, ``matmul`` folds the clouds
            # into one product and copies its result into this layout, even where no
            # gradient is recorded; detached, it runs one batched product, twice as fast
            # (590 clouds: 23 ms against 47, one core).
            scores = torch.matmul(last.weight.detach(),
                                  hidden_layers(inputs).transpose(1, 2))
            if not learning:
                return torch.relu(scores.amax(dim=-1) + last.bias)
            winners = _last_axis_argmax(scores)  # (M, F)
        clouds, count = inputs.shape[:2]
        offsets = torch.arange(clouds, device=inputs.device)[:, None] * count
        chosen, where = torch.unique(winners + offsets, return_inverse=True)
        features = last(hidden_layers(inputs.reshape(clouds * count, -1)[chosen]))  # (U, F)
        return torch.relu(features.gather(0, where))

    def forward(self, obs: ObservationBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """Return the mean and log-std ``(B, 6)`` of the peak component, normalised units.

        The peak component is the one whose density is highest at its own mean
        (weight over the product of its standard deviations): a broad component that
        spans every cluster of actions can carry the most weight while its mean, between
        the clusters, succeeds nowhere (measured on place-nextto: 0.9 of the weight, 1 of
        20 tasks by weight, 3 of 20 by peak).
        """
        log_weights, mean, log_std = self.mixture(obs)
        rows = torch.arange(mean.shape[0], device=mean.device)
        best = (log_weights - log_std.sum(dim=-1)).argmax(dim=-1)
        return mean[rows, best], log_std[rows, best]

    def _normalise(self, actions: torch.Tensor) -> torch.Tensor:
        return (actions - self.action_mid) / self.action_half

    def _denormalise(self, units: torch.Tensor) -> torch.Tensor:
        return self.action_mid + self.action_half * units

    def frames(self, obs: ObservationBatch) -> torch.Tensor | None:
        """Return the yaw ``(B, 2)`` of p_i's and p_j's x axes, or None in the world frame.

        p_i's x axis points from the robot base to target i's cloud centroid. In the
        ``"objects"`` frame p_j's runs along the principal horizontal axis of j's cloud,
        signed toward the end that holds more points (beyond the middle of its extent);
        in ``"beside"``, along the normal of j's side that faces i (see
        :meth:`transforms`). In ``"targets"`` p_i's x axis points from i's centroid to
        j's, p_j's the opposite way. Empty clouds give yaw 0.
        """
        if self.config.action_frame == "world":
            return None
        matrices, _ = self.transforms(obs)
        return torch.atan2(matrices[:, :, 1, 0], matrices[:, :, 0, 0])

    def transforms(self, obs: ObservationBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """Return how the Gaussian's horizontal offsets map to world offsets.

        For part ``k`` (0 is p_i, 1 is p_j) the world offset ``(x, y)`` is
        ``matrices[:, k] @ local + shifts[:, k]``; ``matrices (B, 2, 2, 2)`` are
        orthonormal and ``shifts (B, 2, 2)`` in metres, zero but for ``"handle"``'s,
        ``"beside"``'s and ``"corner"``'s p_j, ``"push"``'s p_i and ``"behind"``'s and
        ``"edge"``'s p_i and p_j.

        In the ``"beside"`` frame, p_j's axes come from the smallest rectangle around the
        horizontal footprint of j's cloud (its top face spans the footprint): x is the
        normal of the rectangle's side that points most nearly toward i's cloud centroid,
        y lies along that side, signed toward i (so the frame may be a reflection: beside
        a rack, the leg nearer i is then on +y). The origin moves out along x by the
        half extents of j's and i's clouds along x, where i's footprint, carried without
        turning, touches j's: a release offset in this frame is the gap between the two.
        ``"corner"`` has the same axes; its origin moves on along y to the end of j's side
        less i's half extent along y, so that i's footprint ends where j's does.
        """
        if self.config.action_frame == "world":
            eye = torch.eye(2, dtype=obs["points"].dtype, device=obs["points"].device)
            batch = obs["points"].shape[0]
            return (eye.expand(batch, 2, 2, 2).clone(),
                    obs["points"].new_zeros((batch, 2, 2)))
        points = obs["points"]
        cloud_i, cloud_j = _target_clouds(obs)
        centre_i = cloud_i[..., :2].mean(dim=1)
        shifts = points.new_zeros((points.shape[0], 2, 2))
        if self.config.action_frame in ("targets", "push", "edge"):
            between = cloud_j[..., :2].mean(dim=1) - centre_i
            toward_j = torch.atan2(between[:, 1], between[:, 0])
            if self.config.action_frame in ("push", "edge"):
                axis = torch.stack([toward_j.cos(), toward_j.sin()], dim=-1)
                shifts[:, 0] = -_half_extent(cloud_i[..., :2], axis)[:, None] * axis
            if self.config.action_frame == "edge":
                shifts[:, 1] = -_half_extent(cloud_j[..., :2], axis)[:, None] * axis
            return (torch.stack([_rotation(toward_j), _rotation(toward_j + math.pi)], dim=1),
                    shifts)
        bearing = torch.atan2(centre_i[:, 1], centre_i[:, 0])
        first = _rotation(bearing)
        if self.config.action_frame == "objects":
            second = _rotation(_principal_axis(cloud_j[..., :2]))
        elif self.config.action_frame in ("handle", "behind"):
            second, shifts[:, 1] = _handle(cloud_j)
            if self.config.action_frame == "behind":
                axis = first[:, :, 0]
                depth = _half_extent(cloud_i[..., :2], axis)[:, None]
                shifts[:, 0] = depth * axis
                shifts[:, 1] = shifts[:, 1] - depth * second[:, :, 0]
        else:
            second, shifts[:, 1] = _beside(cloud_i[..., :2], cloud_j[..., :2],
                                           corner=self.config.action_frame == "corner")
        return torch.stack([first, second], dim=1), shifts

    def _to_world(self, local: torch.Tensor, obs: ObservationBatch) -> torch.Tensor:
        """Map offsets ``(B, 6)`` in the frames to world-axis offsets."""
        out = local.clone()
        if self.config.action_frame != "world":
            matrices, shifts = self.transforms(obs)
            for part in (0, 1):
                xy = local[:, 3 * part:3 * part + 2]
                out[:, 3 * part:3 * part + 2] = (
                    (matrices[:, part] @ xy[..., None])[..., 0] + shifts[:, part])
        if self.config.heights == "support":
            top_i, support_j = self.height_origins(obs)
            out[:, 2] = local[:, 2] + top_i
            out[:, 5] = local[:, 5] + support_j + out[:, 2]
        elif self.config.heights in ("level", "ceiling"):
            if self.config.heights == "ceiling":
                out[:, 2] = local[:, 2] + self._ceiling_offset(obs)
            out[:, 5] = local[:, 5] + out[:, 2] - self._middle_rise(obs)
        return out

    def _to_local(self, world: torch.Tensor, obs: ObservationBatch) -> torch.Tensor:
        """Map world-axis offsets ``(B, 6)`` into the frames (the inverse of ``_to_world``)."""
        out = world.clone()
        if self.config.action_frame != "world":
            matrices, shifts = self.transforms(obs)
            for part in (0, 1):
                xy = world[:, 3 * part:3 * part + 2] - shifts[:, part]
                out[:, 3 * part:3 * part + 2] = (
                    matrices[:, part].transpose(1, 2) @ xy[..., None])[..., 0]
        if self.config.heights == "support":
            top_i, support_j = self.height_origins(obs)
            out[:, 2] = world[:, 2] - top_i
            out[:, 5] = world[:, 5] - support_j - world[:, 2]
        elif self.config.heights in ("level", "ceiling"):
            if self.config.heights == "ceiling":
                out[:, 2] = world[:, 2] - self._ceiling_offset(obs)
            out[:, 5] = world[:, 5] - world[:, 2] + self._middle_rise(obs)
        return out

    @staticmethod
    def _middle_rise(obs: ObservationBatch) -> torch.Tensor:
        """Return ``(B,)`` how much higher j's cloud's middle is than i's (``"level"``)."""
        cloud_i, cloud_j = _target_clouds(obs)
        return _middle(cloud_j) - _middle(cloud_i)

    @staticmethod
    def _ceiling_offset(obs: ObservationBatch) -> torch.Tensor:
        """Return ``(B,)`` the grasp height of i's push ceiling above i's cloud's middle."""
        cloud_i, _ = _target_clouds(obs)
        return push_ceiling(cloud_i) - _middle(cloud_i)

    def height_origins(self, obs: ObservationBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """Return the ``"support"`` heights' origins ``(B,)``: i's top, and j's support.

        Heights are measured from each cloud's middle (halfway between its lowest and
        highest point), the clouds' stand-in for the targets' reference points. The
        first is the top of i's cloud; the second is j's support surface plus the
        height of i's middle above its bottom, so that p_j's height in world offsets is
        the second, plus p_i's, plus the local height (the drop from i's bottom).
        """
        cloud_i, cloud_j = _target_clouds(obs)
        half_i = (cloud_i[..., 2].max(1).values - cloud_i[..., 2].min(1).values) / 2
        return half_i, _support_height(cloud_j) - _middle(cloud_j) + half_i

    def to_units(self, obs: ObservationBatch, actions: torch.Tensor) -> torch.Tensor:
        """Return actions ``(B, 6)`` in the skill's units as this policy's normalised ones.

        That is offsets in its frames and heights, scaled to the bounds' box (-1..1 inside
        it): the units its mean is in.
        """
        return self._normalise(self._to_local(actions, obs))

    def log_prob(self, obs: ObservationBatch, actions: torch.Tensor) -> torch.Tensor:
        """Return ``log pi(a | s)`` ``(B,)`` of actions ``(B, 6)`` in the skill's units."""
        log_weights, mean, log_std = self.mixture(obs)
        # Into the objects' frames (a rigid map: the density needs no Jacobian for it).
        units = self.to_units(obs, actions.to(mean.dtype))[:, None, :]  # against (B, K, 6)
        z = (units - mean) / log_std.exp()
        per_dim = -0.5 * z.pow(2) - log_std - 0.5 * math.log(2 * math.pi)
        per_component = log_weights + per_dim.sum(dim=-1)
        # The Jacobian of a = mid + half * u turns the density into action units.
        return torch.logsumexp(per_component, dim=-1) - self.action_half.log().sum()

    @torch.no_grad()
    def act_batch(self, obs: ObservationBatch, deterministic: bool = False,
                  generator: torch.Generator | None = None) -> torch.Tensor:
        """Return actions ``(B, 6)`` inside the bounds: a mean, or a clipped sample.

        The mean is the peak component's (see :meth:`forward`); a sample comes from a
        component drawn by its weight.
        """
        if deterministic:
            units, _ = self(obs)
        else:
            log_weights, means, log_stds = self.mixture(obs)
            rows = torch.arange(means.shape[0], device=means.device)
            pick = (torch.multinomial(log_weights.exp(), 1, generator=generator)[:, 0]
                    if log_weights.shape[1] > 1 else log_weights.new_zeros(
                        means.shape[0], dtype=torch.long))
            mean, log_std = means[rows, pick], log_stds[rows, pick]
            noise = torch.randn(mean.shape, generator=generator, dtype=mean.dtype)
            units = (mean + log_std.exp() * noise).clamp(-1.0, 1.0)
        actions = self._to_world(self._denormalise(units), obs)
        return torch.minimum(torch.maximum(actions, self.action_mid - self.action_half),
                             self.action_mid + self.action_half)

    def act(self, obs: Mapping[str, np.ndarray], deterministic: bool = False,
            generator: torch.Generator | None = None) -> np.ndarray:
        """Return the action (6,) float64 for one observation of ``SkillEnv``."""
        was_training = self.training
        self.eval()
        try:
            action = self.act_batch(batch_observations([obs]), deterministic, generator)[0]
        finally:
            self.train(was_training)
        # Clip again in float64: float32 rounding can overshoot a bound by an ulp.
        return np.clip(action.double().numpy(), self._low, self._high)

    # -- checkpoints -------------------------------------------------------------------

    def metadata(self) -> dict[str, Any]:
        """Return what a checkpoint records about the policy's inputs."""
        return {
            "format": CHECKPOINT_FORMAT,
            "skill": self.skill,
            "points_per_object": self.points_per_object,
            "max_objects": self.max_objects,
            "task_vector_length": self.scene_length,
            "skills": list(self.layout.skills),
            "action_bounds": [list(self.bounds.low), list(self.bounds.high)],
            "aids": None if self.aids is None else list(self.aids),
            "package_version": _package_version(),
        }

    def checkpoint(self) -> dict[str, Any]:
        """Return the checkpoint dictionary: metadata, config and weights."""
        config = asdict(self.config)
        return {"metadata": self.metadata(),
                "config": {k: list(v) if isinstance(v, tuple) else v for k, v in config.items()},
                "state_dict": {k: v.detach().clone() for k, v in self.state_dict().items()}}

    def save(self, path: str | Path) -> Path:
        """Write the checkpoint to ``path`` atomically (a temporary file, then rename)."""
        return save_checkpoint(self.checkpoint(), path)

    @staticmethod
    def load(path: str | Path, skill: str, *, points_per_object: int | None = None,
             check_version: bool = True) -> PointCloudPolicy:
        """Load a checkpoint for ``skill``; see :func:`load_policy`."""
        return load_policy(path, skill, points_per_object=points_per_object,
                           check_version=check_version)


def _target_clouds(obs: ObservationBatch) -> tuple[torch.Tensor, torch.Tensor]:
    """Return the point clouds ``(B, P, 3)`` of each observation's targets i and j."""
    points = obs["points"]
    targets = obs["targets"].long()
    rows = torch.arange(points.shape[0], device=points.device)
    return points[rows, targets[:, 0]], points[rows, targets[:, 1]]


def _rotation(yaw: torch.Tensor) -> torch.Tensor:
    """Return the rotations ``(B, 2, 2)`` by ``yaw (B,)``."""
    cos, sin = yaw.cos(), yaw.sin()
    return torch.stack([torch.stack([cos, -sin], -1), torch.stack([sin, cos], -1)], -2)


def _principal_axis(flat: torch.Tensor) -> torch.Tensor:
    """Return the yaw ``(B,)`` of clouds' ``(B, P, 2)`` principal axis, toward the denser end."""
    flat = flat - flat.mean(dim=1, keepdim=True)
    sxx, syy = flat[..., 0].pow(2).mean(1), flat[..., 1].pow(2).mean(1)
    sxy = (flat[..., 0] * flat[..., 1]).mean(1)
    axis = 0.5 * torch.atan2(2 * sxy, sxx - syy)
    along = flat[..., 0] * axis.cos()[:, None] + flat[..., 1] * axis.sin()[:, None]
    middle = (along.max(dim=1).values + along.min(dim=1).values) / 2
    # The centroid (0 here) lies beyond the middle on the denser side.
    return torch.where(middle > 0, axis + math.pi, axis)


def _handle(cloud: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Return a hook's ``"handle"`` axes ``(B, 2, 2)`` and origin ``(B, 2)`` from its cloud.

    The hook's L is fitted to the footprint as perception fits it
    (:func:`atr_tamp.sim.estimation._fit_hook`, here over ``HOOK_HEADINGS`` headings):
    of the rectangles around the points and the corners where the two bars could meet,
    the one that puts the most points on the corner's two edges. x runs along the handle
    toward the head, y along the head; the origin is on the handle's line, half a bar's
    width in from the rectangle's edge, at the middle of its length. Offsets are from
    the rectangle's centre, where the hook's estimated frame (its reference) is.
    """
    flat = cloud[..., :2]
    band = (cloud[..., 2].max(1).values - cloud[..., 2].min(1).values).clamp(min=HOOK_BAND)
    headings = torch.arange(HOOK_HEADINGS, dtype=flat.dtype, device=flat.device) * (
        math.pi / 2 / HOOK_HEADINGS)
    u = torch.stack([headings.cos(), headings.sin()], dim=-1)  # (H, 2)
    v = torch.stack([-u[:, 1], u[:, 0]], dim=-1)
    local = torch.stack([flat @ u.T, flat @ v.T], dim=-1)  # (B, P, H, 2)
    low, high = local.min(dim=1).values, local.max(dim=1).values  # (B, H, 2)
    width = band[:, None, None]
    near_low = local <= (low + width)[:, None]  # (B, P, H, 2)
    near_high = local >= (high - width)[:, None]
    # Corner (side_u, side_v): the bar along v at u's low or high end, the bar along u
    # at v's low or high end. For a right-handed frame with the handle along the longer
    # side, only two of the four corners are allowed per heading (see _fit_hook).
    along_u = (high - low)[..., 0] >= (high - low)[..., 1]  # (B, H): handle along u
    scores, frames = [], []
    for side_u in (0, 1):
        for side_v in (0, 1):
            on_u = (near_high if side_u else near_low)[..., 0]
            on_v = (near_high if side_v else near_low)[..., 1]
            score = (on_u | on_v).to(flat.dtype).mean(dim=1)  # (B, H)
            # Handle along u: x = +-u toward the corner, y = -+v (away from the v bar).
            sign_u, sign_v = (1.0 if side_u else -1.0), (1.0 if side_v else -1.0)
            right_u = sign_u * -sign_v > 0  # det[[su, 0], [0, -sv]] > 0
            right_v = -sign_u * sign_v < 0  # det[[0, -su], [sv, 0]] = su * sv > 0
            allowed = torch.where(along_u, torch.tensor(right_u), torch.tensor(right_v))
            scores.append(torch.where(allowed, score, torch.full_like(score, -1.0)))
            x_u = sign_u * u[None].expand_as(low)  # (B, H, 2)
            x_v = sign_v * v[None].expand_as(low)
            frames.append(torch.where(along_u[..., None], x_u, x_v))
    score = torch.stack(scores, dim=-1)  # (B, H, 4)
    area = ((high - low)[..., 0] * (high - low)[..., 1])[..., None]
    flat_best = (score - 1e-6 * area).flatten(1).argmax(dim=1)  # ties: the smaller box
    rows = torch.arange(flat.shape[0], device=flat.device)
    heading, corner = flat_best // 4, flat_best % 4
    x = torch.stack(frames, dim=2)[rows, heading, corner]  # (B, 2)
    y = torch.stack([-x[:, 1], x[:, 0]], dim=-1)
    head = torch.where(along_u[rows, heading], (high - low)[rows, heading, 1],
                       (high - low)[rows, heading, 0])
    handle_line = (-head / 2 + band / 2)[:, None] * y
    return torch.stack([x, y], dim=-1), handle_line


def _min_rectangle(flat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Return the smallest rectangle around clouds' footprints ``(B, P, 2)``.

    Returns its two axes ``(B, 2)`` each (the second is the first turned by 90 degrees)
    and its centre ``(B, 2)``, tried over ``RECTANGLE_HEADINGS`` headings.
    """
    headings = torch.arange(RECTANGLE_HEADINGS, dtype=flat.dtype,
                            device=flat.device) * (math.pi / 2 / RECTANGLE_HEADINGS)
    axes = torch.stack([headings.cos(), headings.sin()], dim=-1)  # (H, 2)
    normals = torch.stack([-axes[:, 1], axes[:, 0]], dim=-1)
    along = flat @ axes.T  # (B, P, H)
    across = flat @ normals.T
    spans = ((along.max(1).values - along.min(1).values)
             * (across.max(1).values - across.min(1).values))  # (B, H)
    best = spans.argmin(dim=1)
    rows = torch.arange(flat.shape[0], device=flat.device)
    centre = ((along.max(1).values + along.min(1).values)[rows, best, None] * axes[best]
              + (across.max(1).values + across.min(1).values)[rows, best, None]
              * normals[best]) / 2
    return axes[best], normals[best], centre


def _beside(flat_i: torch.Tensor, flat_j: torch.Tensor, corner: bool = False
            ) -> tuple[torch.Tensor, torch.Tensor]:
    """Return p_j's ``"beside"`` axes ``(B, 2, 2)`` and origin ``(B, 2)`` from the footprints.

    See ``PointCloudPolicy.transforms``; ``flat_i`` and ``flat_j`` are the clouds' (x, y).
    With ``corner`` the origin is ``"corner"``'s, at the end of the side nearer i.
    """
    axis, normal, centre = _min_rectangle(flat_j)
    rows = torch.arange(flat_j.shape[0], device=flat_j.device)
    toward = flat_i.mean(dim=1) - centre  # (B, 2)
    # The four side normals of the rectangle; x is the one most nearly toward i.
    sides = torch.stack([axis, normal, -axis, -normal], dim=1)
    x = sides[rows, (sides @ toward[..., None])[..., 0].argmax(dim=1)]  # (B, 2)
    y = torch.stack([-x[:, 1], x[:, 0]], dim=-1)
    y = torch.where(((y * toward).sum(-1) < 0)[:, None], -y, y)
    # i is carried without turning, so its reach toward j is its cloud's half extent
    # along x now, as j's is.
    origin = (_half_extent(flat_j, x) + _half_extent(flat_i, x))[:, None] * x
    if corner:
        origin = origin + (_half_extent(flat_j, y) - _half_extent(flat_i, y))[:, None] * y
    return torch.stack([x, y], dim=-1), origin


def _middle(cloud: torch.Tensor) -> torch.Tensor:
    """Return ``(B,)`` the height halfway between a cloud's lowest and highest point."""
    return (cloud[..., 2].max(1).values + cloud[..., 2].min(1).values) / 2


def push_ceiling(cloud: torch.Tensor) -> torch.Tensor:
    """Return the highest grasp-point height ``(B,)`` at which to push clouds ``(B, P, 3)``.

    The fingertips reach ``FINGERTIP_DEPTH`` below the grasp point. Pushed higher than
    ``TIP_RATIO`` half depths above its bottom (the shorter half side of the smallest
    rectangle around its footprint), an object tips; closer than ``FINGER_HOLD`` to its
    top, the fingers slip over it. The scripted push-under goes there (measured on 44
    generated box pushes: within 2 mm of this, read off the clouds).
    """
    from atr_tamp.sim.grips import FINGERTIP_DEPTH
    from atr_tamp.sim.motions import FINGER_HOLD, TIP_RATIO

    axis, normal, _ = _min_rectangle(cloud[..., :2])
    half_depth = torch.minimum(_half_extent(cloud[..., :2], axis),
                               _half_extent(cloud[..., :2], normal))
    bottom, top = cloud[..., 2].min(1).values, cloud[..., 2].max(1).values
    return torch.minimum(bottom + TIP_RATIO * half_depth, top - FINGER_HOLD) + FINGERTIP_DEPTH


def _support_height(cloud: torch.Tensor) -> torch.Tensor:
    """Return the height ``(B,)`` of the surface that clouds ``(B, P, 3)`` hold things on.

    That is the mean height over the central ``SUPPORT_REGION`` of the smallest rectangle
    around the footprint, in its own axes, so that a turned object's sides stay outside
    it. Measured on 88 place-onto scenes against the true support: within 3 mm for
    containers (their floor), 6 mm for boxes and cans, 11 mm for racks. Where no point
    was seen there (a deep container's near wall hides the middle of its floor: 3 of 8
    salt_in_container runs), it is the lowest point within ``SUPPORT_FALLBACK_REGION``
    (the floor by the far wall), and the top where there is none either.
    """
    flat = cloud[..., :2]
    axis, normal, centre = _min_rectangle(flat)
    # 0 at the middle, 1 on the rectangle's sides.
    share = torch.maximum(*(
        ((flat - centre[:, None]) * unit[:, None]).sum(-1).abs()
        / _half_extent(flat, unit)[:, None].clamp(min=1e-6) for unit in (axis, normal)))
    heights = cloud[..., 2]
    inner = (share <= SUPPORT_REGION).to(cloud.dtype)
    count = inner.sum(1)
    mean = (heights * inner).sum(1) / count.clamp(min=1.0)
    wider = share <= SUPPORT_FALLBACK_REGION
    lowest = torch.where(wider, heights, torch.full_like(heights, math.inf)).min(1).values
    top = heights.max(1).values
    return torch.where(count > 0, mean, torch.where(wider.any(1), lowest, top))


def _half_extent(flat: torch.Tensor, axis: torch.Tensor) -> torch.Tensor:
    """Return half the extent ``(B,)`` of clouds ``(B, P, 2)`` along unit axes ``(B, 2)``."""
    along = (flat * axis[:, None, :]).sum(-1)
    return (along.max(1).values - along.min(1).values) / 2


def _mismatches(meta: Mapping[str, Any], skill: str, points_per_object: int | None,
                check_version: bool) -> list[str]:
    expected: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "skill": skill,
        "max_objects": MAX_OBJECTS,
        "task_vector_length": TaskVectorLayout(max_skill_contexts=1, skills=()).length,
    }
    if points_per_object is not None:
        expected["points_per_object"] = points_per_object
    if check_version:
        expected["package_version"] = _package_version()
    return [f"{key} is {meta.get(key)!r}, expected {value!r}"
            for key, value in expected.items() if meta.get(key) != value]


def policy_from_checkpoint(data: Mapping[str, Any], skill: str, *,
                           points_per_object: int | None = None, check_version: bool = True,
                           origin: str = "the checkpoint",
                           bounds: ActionBounds | None = None) -> PointCloudPolicy:
    """Return the policy of a checkpoint dictionary after checking its metadata.

    Args:
        data: The checkpoint dictionary.
        skill: The skill the policy must be for.
        points_per_object: When given, the cloud size the observations will have.
        check_version: Also require the package version it was saved with.
        origin: What to call the checkpoint in errors (its file).
        bounds: The action bounds the skill has now; when given, the checkpoint's must
            be the same.

    Raises:
        CheckpointMismatch: Naming every field that differs from what is expected.
    """
    meta = data.get("metadata") if isinstance(data, Mapping) else None
    if not isinstance(meta, Mapping):
        raise CheckpointMismatch(f"{origin} is not an atr-tamp policy checkpoint (no metadata)")
    if meta.get("format") == 1:
        raise CheckpointMismatch(
            f"{origin} is a format-1 policy checkpoint, which does not record the skill "
            f"codes of its task vectors; record them with `python -m atr_tamp.upgrade "
            f"{origin} --skills S1,S2,...` (the codes format 1 used are listed in "
            f"docs/checkpoints.md)")
    problems = _mismatches(meta, skill, points_per_object, check_version)
    saved_bounds = meta.get("action_bounds")
    if bounds is not None and saved_bounds is not None and [
            list(bounds.low), list(bounds.high)] != [list(v) for v in saved_bounds]:
        problems.append(f"action_bounds are {saved_bounds!r}, the skill's are "
                        f"{[list(bounds.low), list(bounds.high)]!r}")
    if problems:
        raise CheckpointMismatch(
            f"{origin} does not fit skill {skill!r}: " + "; ".join(problems)
            + ". Retrain it with atr-train for this skill and package version"
            + (", or load it with check_version=False" if any(
                p.startswith("package_version") for p in problems) else ""))
    try:
        config = {k: tuple(v) if isinstance(v, list) else v for k, v in data["config"].items()}
        layout = TaskVectorLayout(max_objects=int(meta["max_objects"]), max_skill_contexts=1,
                                  skills=tuple(meta["skills"]))
        low, high = meta["action_bounds"]
        policy = PointCloudPolicy(skill, int(meta["points_per_object"]), PolicyConfig(**config),
                                  int(meta["max_objects"]), layout,
                                  ActionBounds(tuple(low), tuple(high)))
        policy.load_state_dict(data["state_dict"])
        policy.aids = meta.get("aids")
    except (KeyError, TypeError, ValueError, RuntimeError, AttributeError) as error:
        # A config this version does not know (an action frame or a field of a newer
        # one), or weights of other shapes, is as unusable as a mismatched checkpoint.
        raise CheckpointMismatch(f"{origin}: its policy cannot be built: {error}") from error
    return policy


def load_policy(path: str | Path, skill: str, *, points_per_object: int | None = None,
                check_version: bool = True) -> PointCloudPolicy:
    """Load a policy checkpoint written by :meth:`PointCloudPolicy.save` for ``skill``.

    Args:
        path: The checkpoint file.
        skill: The skill the policy must be for.
        points_per_object: When given, the cloud size the observations will have.
        check_version: Also require the package version it was saved with.

    Raises:
        FileNotFoundError: If ``path`` does not exist.
        CheckpointMismatch: If the checkpoint was written for another skill, observation
            layout, task-vector layout or package version; the message names each.
    """
    from atr_tamp.skill import REGISTRY

    path = Path(path)
    data = load_checkpoint(path)
    return policy_from_checkpoint(data, skill, points_per_object=points_per_object,
                                  check_version=check_version, origin=str(path),
                                  bounds=REGISTRY.get(skill).bounds)


__all__ = [
    "ACTION_DIM",
    "ACTION_FRAMES",
    "HEIGHT_FRAMES",
    "WINNER_SEARCHES",
    "CheckpointMismatch",
    "PointCloudPolicy",
    "PolicyConfig",
    "batch_observations",
    "load_policy",
    "policy_from_checkpoint",
    "push_ceiling",
]
