"""Writing a benchmark's section into docs/benchmarks.md, shared by the benchmark scripts."""

from __future__ import annotations

from pathlib import Path

from atr_tamp.files import atomic_write


def section_markers(name: str) -> tuple[str, str]:
    """Return the start and end markers of the section called ``name``."""
    return f"<!-- {name}:start -->", f"<!-- {name}:end -->"


def write_section(path: Path, section: str, start_marker: str, end_marker: str) -> None:
    """Write or replace the section between the markers in ``path``, keeping the rest intact.

    The file is created with a ``# Benchmarks`` header when missing, and replaced
    atomically (temporary file, then ``os.replace``).

    Raises:
        ValueError: if the file has one marker without the other.
    """
    text = path.read_text() if path.is_file() else "# Benchmarks\n"
    start, end = text.find(start_marker), text.find(end_marker)
    if (start < 0) != (end < 0) or end < start:
        raise ValueError(f"{path}: the markers {start_marker} and {end_marker} must both be "
                         "present, in that order, or both absent; fix the file and rerun")
    if start >= 0:
        text = text[:start] + section.rstrip("\n") + text[end + len(end_marker):]
    else:
        text = text.rstrip("\n") + "\n\n" + section
    atomic_write(path, lambda stream: stream.write(text.encode()))
