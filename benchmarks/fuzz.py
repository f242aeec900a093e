"""Fuzz atr-plan --symbolic with mutated copies of the shipped PDDL files.

    python benchmarks/fuzz.py [--cases 5000] [--seed 0] [--timeout 2] [--max-memory 512]
                              [--out docs/benchmarks.md] [--cases-out FILE]

Each case takes the tabletop domain or one of the problems in ``problems/`` (sequential and
single-step), applies one to three seeded mutations (a word deleted, inserted, replaced,
duplicated or moved; parentheses dropped or added; the text cut short; a formula nested
hundreds or thousands of levels deep; objects, atoms or a whole section repeated up to
thousands of times; a scene grown by up to 1000 boxes; huge or negative numbers; bytes
that are not UTF-8; a file above the size limit) and runs the real command, ``atr-plan
--symbolic PROBLEM --domain DOMAIN --timeout T --max-memory M --json`` under its guard, in
a forked child. The child's exit
status, its one-line message and its peak memory (``wait4``) classify the case:

* **clean error**: exit 2 with one line on stderr that names the mutated file;
* **planned**: exit 0 (a plan) or 1 (no plan exists, or a bound was reached: the JSON says
  which);
* **traceback**: exit 3 (an internal error: the guard wrote a traceback) or any other exit;
* **hang**: still running 5 s past ``--timeout`` (the child is then killed);
* **over the memory bound**: a peak resident size above ``--max-memory`` plus 64 MiB.

The targets: 0 tracebacks, 0 hangs and 0 cases over the memory bound. The table is printed
and written between the markers below in ``--out``; the exit status is 1 when a target is
missed.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import platform
import random
import re
import resource
import signal
import statistics
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path

from _markdown import write_section

from atr_tamp import pddl_text
from atr_tamp.cli import plan_main
from atr_tamp.guard import run_guarded

REPO = Path(__file__).resolve().parents[1]
DOMAIN = REPO / "domains" / "tabletop.pddl"
PROBLEMS = sorted((REPO / "problems").rglob("*.pddl"))
START_MARKER = "<!-- fuzz-benchmark:start -->"
END_MARKER = "<!-- fuzz-benchmark:end -->"
#: A case still running this long past --timeout is a hang.
HANG_GRACE = 5.0
#: A peak resident size this far above --max-memory is over the memory bound, MiB.
MEMORY_SLACK_MB = 64
#: Words the mutations insert: PDDL's own, the tabletop domain's and some that are not words.
WORDS = ["(", ")", "define", "domain", "problem", ":domain", ":objects", ":init", ":goal",
         ":action", ":parameters", ":precondition", ":effect", ":types", ":predicates",
         ":constants", ":functions", ":requirements", ":metric", ":derived", "and", "or",
         "not", "imply", "exists", "forall", "when", "increase", "(total-cost)", "minimize",
         "=", "-", "either", "number", "?x", "?i", "?", "on", "under", "nextto", "movable",
         "object", "table", "rack", "0", "-1", "1e308", "99999999999999999999", "1.5", ";",
         "%", "é", "\x00", "?x-y", "a?b"]

Mutation = tuple[str, str]  # (kind, description)


def _words(text: str) -> list[str]:
    """Return the words of ``text``, comments left out."""
    code = re.sub(r";[^\n]*", " ", text)
    return code.replace("(", " ( ").replace(")", " ) ").split()


def _join(words: list[str]) -> str:
    """Return the words as PDDL text, ten to a line (so errors have lines to name)."""
    lines = [" ".join(words[k:k + 10]) for k in range(0, len(words), 10)]
    return "\n".join(lines).replace("( ", "(").replace(" )", ")") + "\n"


def _spans(words: list[str]) -> list[tuple[int, int]]:
    """Return the (start, end) word spans of every parenthesised list."""
    spans, stack = [], []
    for index, word in enumerate(words):
        if word == "(":
            stack.append(index)
        elif word == ")" and stack:
            spans.append((stack.pop(), index + 1))
    return spans


def mutate(text: str, rng: random.Random) -> tuple[str, str]:
    """Apply one seeded mutation to ``text``; return the new text and its kind."""
    words = _words(text) or ["("]
    kind = rng.choice(["delete", "insert", "replace", "duplicate", "move", "paren", "cut",
                       "nest", "repeat", "scale", "number", "bytes", "huge"])
    at = rng.randrange(len(words))
    if kind == "delete":
        del words[at:at + rng.choice([1, 1, 2, 5])]
    elif kind == "insert":
        words.insert(at, rng.choice(WORDS + words))
    elif kind == "replace":
        words[at] = rng.choice(WORDS + words)
    elif kind == "duplicate":
        words.insert(at, words[rng.randrange(len(words))])
    elif kind == "move":
        start, end = rng.choice(_spans(words) or [(0, 1)])
        piece = words[start:end]
        del words[start:end]
        where = rng.randrange(len(words) + 1)
        words[where:where] = piece
    elif kind == "paren":
        if rng.random() < 0.5:
            words.insert(at, rng.choice("()"))
        else:
            parens = [i for i, w in enumerate(words) if w in "()"] or [0]
            del words[rng.choice(parens)]
    elif kind == "cut":
        return text[:rng.randrange(len(text) + 1)], kind
    elif kind == "nest":
        start, end = rng.choice(_spans(words) or [(0, len(words))])
        depth = rng.choice([50, 99, 101, 300, 3000, 30000])
        wrapper = rng.choice([["(", "not"], ["(", "and"], ["("]])
        words[start:end] = wrapper * depth + words[start:end] + [")"] * depth
    elif kind == "repeat":
        start, end = rng.choice(_spans(words) or [(0, len(words))])
        words[end:end] = words[start:end] * rng.choice([2, 10, 100, 1000])
        if rng.random() < 0.5:  # many new objects: grounding that grows
            names = [f"box{k}" for k in range(rng.choice([50, 200, 1000]))]
            marker = words.index(":objects") + 1 if ":objects" in words else at
            words[marker:marker] = [*names, "-", "box"]
    elif kind == "scale" and ":objects" in words and ":init" in words:
        # A valid, larger scene: grounding and search grow, the bounds must hold.
        names = [f"box{k}" for k in range(rng.choice([20, 60, 200, 1000]))]
        where = words.index(":init") + 1
        words[where:where] = [w for name in names
                              for w in ("(", "on", name, "table", ")", "(", "inworkspace", name,
                                        ")")]
        where = words.index(":objects") + 1
        words[where:where] = [*names, "-", "box"]
    elif kind == "number":
        words.insert(at, rng.choice(["0", "-1", "1e308", "nan", "99999999999999999999", "1.5"]))
    elif kind == "bytes":
        cut = rng.randrange(len(text) + 1)
        garbage = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        return text[:cut] + garbage.decode("latin-1") + text[cut:], kind
    else:  # huge: a file above the size limit, or just under it
        size = pddl_text.MAX_FILE_BYTES + rng.choice([-4096, 1])
        return text + ";" * max(size - len(text.encode()), 0) + "\n", kind
    return _join(words), kind


@dataclass
class Case:
    """One fuzz case and its outcome."""

    case: int
    target: str
    mutations: str
    outcome: str = ""
    exit: int | None = None
    status: str = ""
    seconds: float = 0.0
    peak_mb: float = 0.0
    message: str = ""


def _child(problem: Path, domain: Path, timeout: float, max_memory: float, out: Path) -> None:
    """Run atr-plan in this (forked) process and exit with its code; never returns."""
    code = 99
    try:
        fd = os.open(out, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        signal.alarm(int(timeout + HANG_GRACE))
        # A safety net for the machine: the planner's own ceiling is --max-memory.
        cap = int((max_memory * 4 + 2048) * 2**20)
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        code = run_guarded("atr-plan", plan_main, [
            "--symbolic", str(problem), "--domain", str(domain), "--timeout", str(timeout),
            "--max-memory", str(max_memory), "--json"])
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def run_case(case: Case, problem: Path, domain: Path, mutated: Path, timeout: float,
             max_memory: float, work: Path) -> Case:
    """Run one case in a forked child and classify its outcome."""
    out = work / "output.txt"
    started = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        _child(problem, domain, timeout, max_memory, out)
    _, status, usage = os.wait4(pid, 0)
    case.seconds = time.perf_counter() - started
    case.peak_mb = usage.ru_maxrss / 1024
    text = out.read_text(errors="replace")
    lines = [line for line in text.splitlines() if line.strip()]
    if os.WIFSIGNALED(status):
        signum = os.WTERMSIG(status)
        case.outcome = "hang" if signum == signal.SIGALRM else "traceback"
        case.message = f"killed by signal {signum}"
    else:
        case.exit = os.WEXITSTATUS(status)
        case.message = next((line for line in lines if line.startswith("atr-plan:")),
                            lines[0] if lines else "")[:300]
        if case.exit == 2 and str(mutated) in case.message and "Traceback" not in text:
            case.outcome = "clean error"
        elif case.exit in (0, 1) and "Traceback" not in text:
            case.outcome = "planned"
            try:
                case.status = json.loads(lines[-1])["status"]
            except (IndexError, ValueError, KeyError):
                case.outcome = "traceback"
        else:
            case.outcome = "traceback"
    if case.peak_mb > max_memory + MEMORY_SLACK_MB:
        case.outcome += " (over the memory bound)"
    return case


def run_all(cases: int, seed: int, timeout: float, max_memory: float) -> list[Case]:
    """Run the seeded cases one after another; return them with their outcomes."""
    results = []
    sources = [DOMAIN, *PROBLEMS]
    salt = REPO / "problems" / "salt_in_container.pddl"
    with tempfile.TemporaryDirectory(prefix="atr-fuzz-") as folder:
        work = Path(folder)
        os.environ["ATR_TAMP_CACHE"] = str(work / "cache")  # crash files stay in here
        for number in range(cases):
            rng = random.Random(f"{seed}-{number}")
            source = rng.choice(sources)
            text, kinds = source.read_text(), []
            for _ in range(rng.choice([1, 1, 2, 3])):
                text, kind = mutate(text, rng)
                kinds.append(kind)
            mutated = work / f"case-{number}.pddl"
            mutated.write_bytes(text.encode("utf-8", errors="surrogateescape")
                                if "bytes" not in kinds else text.encode("latin-1", "replace"))
            problem, domain = (salt, mutated) if source == DOMAIN else (mutated, DOMAIN)
            case = Case(number, str(source.relative_to(REPO)), "+".join(kinds))
            results.append(run_case(case, problem, domain, mutated, timeout, max_memory, work))
            mutated.unlink()
            if (number + 1) % 250 == 0:
                counts = collections.Counter(c.outcome for c in results)
                print(f"{number + 1} cases: {dict(counts)}", file=sys.stderr, flush=True)
    return results


def _kind(message: str) -> str:
    """Return an error message without its file, line and quoted names."""
    message = re.sub(r"^atr-plan: (error: )?", "", message)
    message = re.sub(r"^\S+?\.pddl(:\d+)?: ", "", message)
    message = re.sub(r"'[^']*'|\"[^\"]*\"|\([^()]*\)|\d+", "…", message)
    return message[:90]


def section(results: list[Case], args: argparse.Namespace, seconds: float) -> str:
    """Return the Markdown section of a run."""
    outcomes = collections.Counter(c.outcome.split(" (")[0] for c in results)
    statuses = collections.Counter(c.status for c in results if c.outcome == "planned")
    over = sum("over the memory bound" in c.outcome for c in results)
    peaks = [c.peak_mb for c in results]
    slowest = max(results, key=lambda c: c.seconds)
    command = (f"python benchmarks/fuzz.py --cases {args.cases} --seed {args.seed} "
               f"--timeout {args.timeout:g} --max-memory {args.max_memory:g}")
    lines = [
        START_MARKER,
        "## Fuzzing `atr-plan --symbolic` with mutated PDDL (`benchmarks/fuzz.py`)",
        "",
        f"Produced by `{command}` on {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC in "
        f"{seconds / 60:.1f} min ({platform.platform()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}).",
        "",
        "Each case mutates the tabletop domain or one of the shipped problems one to three "
        "times (see the script's docstring) and runs the real command under its guard in a "
        "forked child. Targets: 0 tracebacks, 0 hangs (5 s past `--timeout`), 0 cases over "
        f"the memory bound (`--max-memory` + {MEMORY_SLACK_MB} MiB of peak resident size).",
        "",
        "| Cases | Clean errors (exit 2, naming the file) | Planned (exit 0 / 1) | Tracebacks |"
        " Hangs | Over the memory bound | Peak memory, median / max | Slowest case |",
        "|---|---|---|---|---|---|---|---|",
        f"| {len(results)} | {outcomes['clean error']} | {outcomes['planned']} "
        f"({', '.join(f'{k} {v}' for k, v in sorted(statuses.items()))}) | "
        f"{outcomes['traceback']} | {outcomes['hang']} | {over} | "
        f"{statistics.median(peaks):.0f} / {max(peaks):.0f} MiB | {slowest.seconds:.1f} s "
        f"({slowest.mutations}) |",
        "",
        "| Mutation | Cases | Clean errors | Planned | Tracebacks | Hangs | Max seconds |",
        "|---|---|---|---|---|---|---|",
    ]
    by_kind: dict[str, list[Case]] = collections.defaultdict(list)
    for case in results:
        for kind in set(case.mutations.split("+")):
            by_kind[kind].append(case)
    for kind, cases in sorted(by_kind.items()):
        count = collections.Counter(c.outcome.split(" (")[0] for c in cases)
        lines.append(f"| {kind} | {len(cases)} | {count['clean error']} | {count['planned']} | "
                     f"{count['traceback']} | {count['hang']} | "
                     f"{max(c.seconds for c in cases):.1f} |")
    messages = collections.Counter(_kind(c.message) for c in results
                                   if c.outcome == "clean error")
    lines += ["", "The most frequent clean errors (file, line and names left out):", ""]
    lines += [f"- {count}: {message}" for message, count in messages.most_common(8)]
    bad = [c for c in results if c.outcome.split(" (")[0] in ("traceback", "hang")
           or "over the memory bound" in c.outcome]
    if bad:
        lines += ["", "Cases that missed a target:", ""]
        lines += [f"- case {c.case} ({c.target}, {c.mutations}): {c.outcome}, {c.message}"
                  for c in bad[:20]]
    lines.append(END_MARKER)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=2.0)
    parser.add_argument("--max-memory", type=float, default=512.0)
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "benchmarks.md")
    parser.add_argument("--cases-out", type=Path, default=None,
                        help="also write every case as one JSON line to this file")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    results = run_all(args.cases, args.seed, args.timeout, args.max_memory)
    text = section(results, args, time.perf_counter() - started)
    print(text)
    if args.cases_out is not None:
        args.cases_out.write_text("".join(json.dumps(asdict(c)) + "\n" for c in results))
    write_section(args.out, text, START_MARKER, END_MARKER)
    missed = [c for c in results if c.outcome.split(" (")[0] in ("traceback", "hang")
              or "over the memory bound" in c.outcome]
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
