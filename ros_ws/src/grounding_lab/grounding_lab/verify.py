"""python -m grounding_lab.verify REFERENCE CANDIDATE: does a fresh run reproduce results/?

Compares every figure and every verdict of the results files (evidence.json, metrics.json and
each preset's evaluation.json and metrics.json) and prints one line. Figures must be equal
exactly when both runs used the portable build on the same canonical data set, the case that
reproduces to the number on every x86-64 CPU; otherwise within TOLERANCE (relative, with
ABSOLUTE_FLOOR for figures near 0). The native-build perturbation's figures (perturbed/native)
come from the -march=native -ffast-math build, which sums in another order on each CPU; training
amplifies that, so with few seeds its intervals move by a fifth between CPUs, and a verdict decided
by those figures moves with them (at full size one native verdict went from "agrees" to "not shown",
its worst p from 0.0027 to 0.0047, on a second AMD EPYC). Its figures and verdicts are counted and
not compared; every other verdict, and every claim's fragile flag, must be equal. Timings, the code
commit and the machine's folders are not figures and are not compared.

Exit status 0: reproduced; 1: a figure or verdict differs; 2: a file is missing or unreadable.
"""
import argparse
import json
import math
import sys
from pathlib import Path

FILES = ("evidence.json", "metrics.json", "default/evaluation.json", "default/metrics.json",
         "paper/evaluation.json", "paper/metrics.json")
TOLERANCE = 0.05
ABSOLUTE_FLOOR = 0.01
TIMING_WORDS = ("seconds", "elapsed", "wall")
TIMING_ENDINGS = ("_per_s", "_per_s_cpu", "_s", "_ms")
PLACE_KEYS = {"commit", "data", "data_path", "out", "run", "march"}
PLACE_ENDINGS = ("_dir", "_path", "_file")


def is_timing_or_place(key):
    """Timings (seconds, rates) and where a run lay (folders, commit, the CPU level of the code)."""
    key = str(key).lower()
    return (any(w in key for w in TIMING_WORDS) or key.endswith(TIMING_ENDINGS) or key in PLACE_KEYS
            or key.endswith(PLACE_ENDINGS))


def walk(obj, path=()):
    """(path, leaf) for every leaf of a JSON tree, skipping timings and places."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            if not is_timing_or_place(k):
                yield from walk(v, path + (str(k),))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from walk(v, path + (str(i),))
    else:
        yield path, obj


def exact_expected(reference, candidate):
    """Equality to the number is promised only for the portable build on the same canonical data."""
    records = [d.get("provenance") or {} for d in (reference, candidate)]
    return all(r.get("build") == "portable" and r.get("canonical_data") for r in records) and \
        records[0].get("data_sha256") == records[1].get("data_sha256")


def from_native_build(path):
    """A figure of the native-build perturbation: machine-dependent by design."""
    return any(a == "perturbed" and b == "native" for a, b in zip(path, path[1:]))


def compare(reference, candidate, exact):
    """Counts of figures and verdicts compared and of the native build's (not compared),
    differing figures and differing verdicts, and the worst ones."""
    ref, cand = dict(walk(reference)), dict(walk(candidate))
    out = {"figures": 0, "native": 0, "native_verdicts": 0, "native_verdicts_equal": 0, "differ": [], "verdicts": 0,
           "verdicts_differ": [], "missing": []}
    for path, a in ref.items():
        if path not in cand:
            out["missing"].append("/".join(path))
            continue
        b = cand[path]
        if path[-1] == "verdict" and from_native_build(path):
            out["native_verdicts"] += 1
            out["native_verdicts_equal"] += a == b
        elif path[-1] == "verdict":
            out["verdicts"] += 1
            if a != b:
                out["verdicts_differ"].append(("/".join(path), a, b))
        elif isinstance(a, (int, float)) and not isinstance(a, bool) and isinstance(b, (int, float)):
            if from_native_build(path):
                out["native"] += 1
                continue
            out["figures"] += 1
            same = a == b or (math.isnan(a) and math.isnan(b)) if exact else \
                abs(a - b) <= max(TOLERANCE * max(abs(a), abs(b)), ABSOLUTE_FLOOR)
            if not same:
                out["differ"].append(("/".join(path), a, b))
        elif a != b:
            out["differ"].append(("/".join(path), a, b))
    return out


def load(folder, name):
    path = Path(folder) / name
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise SystemExit(f"verify: cannot read {path}: {err}") from None


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m grounding_lab.verify", description=__doc__.split("\n")[0])
    p.add_argument("reference", help="the committed results (results/ or results/quick)")
    p.add_argument("candidate", help="the fresh run's folder")
    p.add_argument("--show", type=int, default=5, help="differences listed (default 5)")
    a = p.parse_args(argv)
    try:
        evidence = [load(a.reference, "evidence.json"), load(a.candidate, "evidence.json")]
    except SystemExit as err:
        print(err, file=sys.stderr)
        return 2
    exact = exact_expected(*evidence)
    total = {"figures": 0, "native": 0, "native_verdicts": 0, "native_verdicts_equal": 0, "differ": [], "verdicts": 0,
             "verdicts_differ": [], "missing": []}
    for name in FILES:
        if not (Path(a.reference) / name).is_file():
            continue
        try:
            got = compare(load(a.reference, name), load(a.candidate, name), exact)
        except SystemExit as err:
            print(err, file=sys.stderr)
            return 2
        for k in total:
            total[k] += got[k] if isinstance(got[k], int) else [(name,) + tuple(x) if isinstance(x, tuple)
                                                                else (name, x) for x in got[k]]
    for name, *row in (total["verdicts_differ"] + total["differ"] + total["missing"])[:a.show]:
        print(f"verify: {name}: " + " | ".join(map(str, row)), file=sys.stderr)
    rule = "equal to the number (portable build, canonical data)" if exact else \
        f"within {TOLERANCE:.0%} (relative, {ABSOLUTE_FLOOR} absolute floor)"
    ok = not (total["differ"] or total["verdicts_differ"] or total["missing"])
    print(f"verify: {total['figures'] - len(total['differ'])} of {total['figures']} figures {rule}, "
          f"{total['native']} figures and {total['native_verdicts']} verdicts of the native build not compared "
          f"(machine-dependent; {total['native_verdicts_equal']} of those verdicts equal), "
          f"{total['verdicts'] - len(total['verdicts_differ'])} of {total['verdicts']} verdicts equal, "
          f"{len(total['missing'])} missing: " + ("REPRODUCED" if ok else "NOT REPRODUCED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
