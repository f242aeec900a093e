"""The data files installed with the package: the domain, the problems, the training configs.

The repository keeps them in its top-level ``domains/``, ``problems/`` and ``skills/``
folders; ``pyproject.toml`` installs the first two as the data-only packages
``atr_tamp.domains`` and ``atr_tamp.problems`` and the YAMLs with ``atr_tamp_skills``, so a
wheel carries them inside ``atr_tamp/``. Every function here reads them through
:mod:`importlib.resources` and returns a real filesystem path: a package imported from a zip
file is copied into a cache folder that lives as long as the process.

The folders are found through the regular package ``atr_tamp`` rather than by importing the
data-only sub-packages: in a wheel they lie inside ``atr_tamp/``; an editable install
(``pip install -e .``) or a source checkout imports ``atr_tamp`` from the source tree, whose
``domains/`` and ``problems/`` stand beside it, where the mapping points (setuptools'
editable finder cannot import a sub-package without ``__init__.py`` mapped outside its
parent's folder).
"""

from __future__ import annotations

import atexit
import contextlib
import os
from functools import cache
from importlib.resources import as_file, files
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

#: The shipped tabletop domain's file name in ``atr_tamp.domains``.
DOMAIN_FILE = "tabletop.pddl"
#: The folder of single-step evaluation problems in ``atr_tamp.problems``, one per skill.
SINGLE_STEP = "single_step"
_SUFFIX = ".pddl"

# Files and folders copied out of a zipped package; closed (and deleted) at exit.
_CACHE = contextlib.ExitStack()
atexit.register(_CACHE.close)


def _copy_tree(source: Traversable, target: Path) -> None:
    """Copy a resource folder to ``target``, recursively."""
    target.mkdir(parents=True, exist_ok=True)
    for child in source.iterdir():
        if child.is_dir():
            _copy_tree(child, target / child.name)
        else:
            (target / child.name).write_bytes(child.read_bytes())


def _on_disk(resource: Traversable) -> Path:
    """Return ``resource`` as a real filesystem path, copying it into the cache if need be."""
    if isinstance(resource, Path):
        return resource
    if resource.is_file():
        return _CACHE.enter_context(as_file(resource))
    import tempfile  # only for a zipped package: a plain install does not pay for it

    folder = Path(_CACHE.enter_context(tempfile.TemporaryDirectory(prefix="atr_tamp-")))
    _copy_tree(resource, folder / resource.name)
    return folder / resource.name


@cache
def _data_folder(package: str, folder: str) -> Path:
    """Return the folder of the data-only package ``atr_tamp.<package>``.

    Args:
        package: The sub-package's last name (``"domains"`` or ``"problems"``).
        folder: The repository folder it is mapped from, for an editable install.

    Raises:
        FileNotFoundError: Neither the installed package nor the source tree holds it.
    """
    anchor = files("atr_tamp")
    shipped = anchor / package
    if shipped.is_dir():
        # An installed wheel: the data lie inside atr_tamp/ (a namespace package, whose
        # files() would be a MultiplexedPath; the parent package gives a plain path).
        return _on_disk(shipped)
    if isinstance(anchor, Path):
        source = anchor.parent / folder
        if source.is_dir():
            return source
    raise FileNotFoundError(f"the package's {folder}/ folder is not installed "
                            f"(looked in {shipped})")


def domain_path() -> Path:
    """Return the path of the shipped tabletop domain, ``tabletop.pddl``.

    Returns:
        A real file; :func:`atr_tamp.vocabulary.default_domain_path` prefers a
        ``domains/tabletop.pddl`` in the working directory over it.

    Raises:
        FileNotFoundError: The package was installed without its data files.
    """
    path = _data_folder("domains", "domains") / DOMAIN_FILE
    if not path.is_file():
        raise FileNotFoundError(f"the shipped domain {path} is missing")
    return path


def problems_dir() -> Path:
    """Return the folder of the shipped problems.

    Returns:
        The folder that holds the sequential problems (``salt_in_container.pddl``, ...) and
        ``single_step/<skill>/`` with each skill's single-step evaluation problems.

    Raises:
        FileNotFoundError: The package was installed without its data files.
    """
    return _data_folder("problems", "problems")


def single_step_dir(skill: str) -> Path:
    """Return the folder of a skill's shipped single-step problems.

    Args:
        skill: The skill's PDDL action name, e.g. ``place-onto``.

    Returns:
        ``problems/single_step/<skill>``; the folder does not exist for a skill that ships
        no single-step problems (a third-party plugin), and callers check that.
    """
    return problems_dir() / SINGLE_STEP / skill


def training_config(name: str) -> Path:
    """Return the path of a training config shipped with the built-in skills.

    Args:
        name: The config's name with or without ``.yaml``, e.g. ``"training_pull_with"``
            or ``"training_place_onto.yaml"``.

    Returns:
        The YAML file in the ``atr_tamp_skills`` package (the repository's ``skills/``).

    Raises:
        FileNotFoundError: No shipped config has that name; the message lists the names.
    """
    folder = files("atr_tamp_skills")
    file_name = name if name.endswith(".yaml") else f"{name}.yaml"
    resource = folder / file_name
    if "/" in file_name or os.sep in file_name or not resource.is_file():
        names = sorted(child.name.removesuffix(".yaml") for child in folder.iterdir()
                       if child.name.endswith(".yaml"))
        raise FileNotFoundError(f"no shipped training config {name!r}; "
                                f"shipped: {', '.join(names)}")
    return _on_disk(resource)


def shipped_problems() -> list[str]:
    """Return the names of the shipped problems, as :func:`resolve_problem` accepts them.

    Returns:
        The sequential problems' names (``salt_in_container``, ...), then the single-step
        ones as ``single_step/<skill>/<name>``, each group sorted.
    """
    root = problems_dir()
    sequential = sorted(path.stem for path in root.glob(f"*{_SUFFIX}"))
    single = sorted(path.relative_to(root).with_suffix("").as_posix()
                    for path in root.glob(f"{SINGLE_STEP}/*/*{_SUFFIX}"))
    return sequential + single


def _not_found(argument: str, parts: tuple[str, ...]) -> FileNotFoundError:
    """Return the error for a problem that is neither a file nor a shipped name."""
    root = problems_dir()
    if len(parts) == 3 and parts[0] == SINGLE_STEP and (root / SINGLE_STEP / parts[1]).is_dir():
        names = sorted(path.stem for path in (root / SINGLE_STEP / parts[1]).glob(f"*{_SUFFIX}"))
        listing = f"shipped {SINGLE_STEP}/{parts[1]}/ problems: {', '.join(names)}"
    else:
        names = [name for name in shipped_problems() if not name.startswith(SINGLE_STEP)]
        skills = sorted(path.name for path in (root / SINGLE_STEP).iterdir() if path.is_dir())
        listing = (f"shipped problems: {', '.join(names)}; and {SINGLE_STEP}/<skill>/<name> "
                   f"for the skills {', '.join(skills)}")
    return FileNotFoundError(f"no problem file {argument} and no shipped problem of that "
                             f"name ({listing})")


def resolve_problem(argument: str | os.PathLike[str]) -> Path:
    """Return the problem file that a command-line argument names.

    An existing file wins, whatever its name. Otherwise the argument names a shipped problem
    relative to ``problems/``, with or without ``.pddl`` and with or without a leading
    ``problems/``: ``salt_in_container``, ``salt_in_container.pddl``,
    ``problems/salt_in_container.pddl`` or ``single_step/place-onto/cream_onto_sugar``.

    Args:
        argument: A path, or the name of a shipped problem.

    Returns:
        The path as given when it is a file, else the shipped problem's file.

    Raises:
        FileNotFoundError: Neither; the message lists the shipped problems' names.
    """
    given = Path(argument)
    if given.is_file():
        return given
    relative = PurePosixPath(Path(argument).as_posix())
    parts = relative.parts
    if parts[:1] == ("problems",):
        parts = parts[1:]
    if parts and not relative.is_absolute() and ".." not in parts:
        name = parts[-1] if parts[-1].endswith(_SUFFIX) else parts[-1] + _SUFFIX
        candidate = problems_dir().joinpath(*parts[:-1], name)
        if candidate.is_file():
            return candidate
    raise _not_found(str(argument), tuple(parts))
