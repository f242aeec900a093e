"""Upgrade a format-1 policy checkpoint to the current format.

Format 1 did not record the skill codes its task vectors were encoded with, nor the
action bounds; a policy observes the code of its own skill, so loading it with other
codes would feed it inputs it never saw. This records both::

    python -m atr_tamp.upgrade POLICY.pt --skills SKILL,SKILL,...

``--skills`` lists the skill names in code order, as the atr-tamp that trained the
policy had them (docs/checkpoints.md lists the order format 1 used). The bounds are the
registered skill's now (check that they are the ones it was trained with). The file is
rewritten atomically, or written to ``--out``.

Exit codes: 0 upgraded; 2 bad input (unreadable file, not a format-1 policy checkpoint,
skill not in ``--skills`` or not registered).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from atr_tamp.checkpoints import CheckpointError, load_checkpoint, save_checkpoint


def upgrade(path: Path, skills: Sequence[str], out: Path | None = None) -> Path:
    """Rewrite the format-1 policy checkpoint ``path`` in the current format; return the file.

    Raises:
        CheckpointError: If it cannot be read or is not a format-1 policy checkpoint.
        ValueError: If its skill is not among ``skills``.
        SkillError: If its skill is not registered.
    """
    from atr_tamp.policy import CHECKPOINT_FORMAT
    from atr_tamp.skill import REGISTRY

    data = load_checkpoint(path, required=("metadata", "config", "state_dict"))
    meta = dict(data["metadata"])
    if meta.get("format") != 1:
        raise CheckpointError(f"{path}: not a format-1 policy checkpoint (format "
                              f"{meta.get('format')!r})")
    skill = meta.get("skill")
    if skill not in skills:
        raise ValueError(f"{path} is a {skill!r} policy; --skills must name it")
    bounds = REGISTRY.get(skill).bounds
    meta.update(format=CHECKPOINT_FORMAT, skills=list(skills),
                action_bounds=[list(bounds.low), list(bounds.high)])
    return save_checkpoint({**data, "metadata": meta}, out or path)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``python -m atr_tamp.upgrade`` and return its exit code."""
    parser = argparse.ArgumentParser(prog="python -m atr_tamp.upgrade",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", type=Path, help="the format-1 policy checkpoint")
    parser.add_argument("--skills", required=True,
                        help="the skill names in code order, comma-separated")
    parser.add_argument("--out", type=Path, default=None,
                        help="write the upgraded checkpoint here (default: in place)")
    args = parser.parse_args(argv)
    skills = [name.strip() for name in args.skills.split(",") if name.strip()]
    try:
        written = upgrade(args.checkpoint, skills, args.out)
    except (OSError, ValueError) as error:
        print(f"atr_tamp.upgrade: error: {error}", file=sys.stderr)
        return 2
    print(f"upgraded {args.checkpoint} -> {written}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
