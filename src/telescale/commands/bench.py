"""Usage: python scripts/bench_trial.py [--against REV] [--repeats 3] [--jobs 1] [--seed 0] [--replay]

Wall time of headless trials: the paper's protocol scenarios (c = 0.3, 0.2, 0.1, positional,
velocity) at 0 and 750 ms with the typical participant, one trial each (the mix).

Without --against, one run of the mix on this tree: per trial whether it completed, simulated and
wall time, real-time factor, weighted error and errors by kind.

With --against REV (a commit, tag or branch), an A/B in one run on one machine: REV is checked out
in a temporary git work tree, and every trial of the mix runs ``--repeats`` times on each tree,
alternating before/after, each in a fresh process. It prints, per trial and for the whole mix, the
median wall time before and after and their ratio, and the bare ``mj_step`` rate of each tree's
scene (a recorded scripted transfer replayed without Python around the step), measured in the same
run so the figures can be read against the machine's speed. With ``--jobs 2`` the before and after
of one repeat run side by side, one per core.

With --replay, the workload is fixed whatever either tree's operator model does: the synthetic
operator's master commands for each trial of the mix are recorded once on this tree (every tick,
exact floats) and replayed by the replay operator, each run a fresh ``run_trial.py --operator
replay`` process as a user runs it, timed whole. It first checks that each replay reproduces its
synthetic trial (the same time and weighted error) and reports the operator's own cost (the
synthetic trial's process wall minus its replay's); with --against REV the replays are the A/B.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from telescale.tools.cli import Parser, fail, nonneg_int, positive_int

# This tree's package (an editable checkout's src/ or an installed site-packages), and the git
# checkout an A/B is made in (--against: the working directory's).
SRC = Path(__file__).resolve().parents[2]


def _root() -> Path:
    out = subprocess.run(
        ["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        fail("--against needs a git checkout of telescale as the working directory")
    return Path(out.stdout.strip())


SCENARIOS = ("c=0.3", "c=0.2", "c=0.1", "positional", "velocity")
MIX = [(s, d) for d in (0.0, 750.0) for s in SCENARIOS]

_TRIAL = """
import json, sys
from telescale.study import scaling_for
from telescale.trial import TrialConfig, run_trial
r = run_trial(TrialConfig(scaling=scaling_for(sys.argv[1]), delay_s=float(sys.argv[2]) / 1000,
                          seed=int(sys.argv[3])))
kinds = ", ".join(f"{k} {v}" for k, v in r.counts.items() if v) or "-"
print(json.dumps({"wall": r.wall_seconds, "sim": r.sim_seconds, "error": r.weighted_error,
                  "completed": r.completed, "kinds": kinds}))
"""

_RECORD = """
import json, sys
from telescale.operator.recording import RecordingOperator
from telescale.study import scaling_for
from telescale.trial import TrialConfig, run_trial
kept = []
cfg = TrialConfig(scaling=scaling_for(sys.argv[1]), delay_s=float(sys.argv[2]) / 1000,
                  seed=int(sys.argv[3]))
r = run_trial(cfg, wrap=lambda op: kept.append(RecordingOperator(op)) or kept[0])
rows = kept[0].save_csv(sys.argv[4])
print(json.dumps({"sim": r.sim_seconds, "error": r.weighted_error, "status": r.status,
                  "rows": rows}))
"""

_BARE = """
import json
try:
    from telescale.tools.bench import record_transfer, time_bare_replay
except ImportError:  # a tree from before telescale.tools
    from telescale.bench import record_transfer, time_bare_replay
rec = record_transfer()
rates = sorted(len(rec.ctrl) / time_bare_replay(rec) for _ in range(3))
print(json.dumps({"rate": rates[1], "steps": len(rec.ctrl)}))
"""


def _run(code: str, src: Path, *args: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "TELESCALE_SCENE"}
    env.update(PYTHONPATH=str(src), OMP_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", code, *args], env=env, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        raise RuntimeError(f"benchmark child failed in {src}:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def trial(src: Path, scenario: str, delay: float, seed: int) -> dict:
    """One trial of the mix on the tree whose package is under ``src``, in a fresh process."""
    return _run(_TRIAL, src, scenario, str(delay), str(seed))


def bare_rate(src: Path) -> dict:
    """Bare mj_step steps/s of that tree's scene (median of 3 replays of a scripted transfer)."""
    return _run(_BARE, src)


def _trial_script(src: Path) -> list[str]:
    """How a user runs a trial on the tree whose package is under ``src``."""
    script = src.parent / "scripts" / "run_trial.py"
    return [str(script)] if script.exists() else ["-m", "telescale", "trial"]


def cli_trial(src: Path, argv: list[str]) -> dict:
    """One ``run_trial.py`` process on that tree, timed whole; its JSON's time and error."""
    import time

    env = {k: v for k, v in os.environ.items() if k != "TELESCALE_SCENE"}
    env.update(PYTHONPATH=str(src), OMP_NUM_THREADS="1")
    with tempfile.TemporaryDirectory(prefix="telescale-bench-") as tmp:
        out = os.path.join(tmp, "r.json")
        t0 = time.perf_counter()
        done = subprocess.run(
            [sys.executable, *_trial_script(src), *argv, "--quiet", "--out", out],
            env=env, capture_output=True, text=True, check=False,
        )  # fmt: skip
        wall = time.perf_counter() - t0
        if done.returncode not in (0, 1):
            raise RuntimeError(f"run_trial failed in {src}:\n{done.stderr[-2000:]}")
        with open(out) as f:
            r = json.load(f)
    # The record as a whole, apart from how and where it was made, for the A/B's check that
    # both trees wrote the same record.
    kept = {k: v for k, v in r.items() if k not in ("wall_seconds", "environment", "host")}
    return {
        "process": wall,
        "sim": r["time_s"],
        "error": r["weighted_error"],
        "status": r["status"],
        "record": hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest(),
    }


def _mix_argv(s: str, d: float, seed: int) -> list[str]:
    return ["--preset", s, "--delay", f"{d:g}", "--seed", str(seed)]


def replay(args) -> int:
    """--replay: record the mix's master commands once, check the replays, time them."""
    import time

    with tempfile.TemporaryDirectory(prefix="telescale-replay-") as tmp:
        csvs, synthetic = {}, {}
        for s, d in MIX:
            path = os.path.join(tmp, f"{s}-{d:g}.csv".replace("=", ""))
            t0 = time.perf_counter()
            rec = _run(_RECORD, SRC, s, str(d), str(args.seed), path)
            print(f"recorded {s} at {d:g} ms: {rec['rows']} rows ({time.perf_counter() - t0:.1f} s)",
                  file=sys.stderr, flush=True)  # fmt: skip
            csvs[(s, d)], synthetic[(s, d)] = path, rec
        bad = []
        for key, path in csvs.items():
            r = cli_trial(
                SRC, _mix_argv(*key, args.seed) + ["--operator", "replay", "--master", path]
            )
            if (r["sim"], r["error"]) != (synthetic[key]["sim"], synthetic[key]["error"]):
                bad.append(f"{key}: synthetic {synthetic[key]['sim']} s, error "
                           f"{synthetic[key]['error']}; replay {r['sim']} s, error {r['error']}")  # fmt: skip
        if bad:
            print("the replays do not reproduce their synthetic trials:\n" + "\n".join(bad))
            return 1
        print(f"all {len(MIX)} replays reproduce their synthetic trials (time and weighted error)")
        if args.against:
            with checkout(args.against) as (commit, tree):
                return _ab_replay(args, tree / "src", SRC, commit, csvs)
        print(f"bare mj_step: {bare_rate(SRC)['rate']:.0f} steps/s (this tree's scene)")
        print(f"{'trial':<12}{'delay':>7}{'synthetic s':>13}{'replay s':>10}{'operator':>10}")
        tot_s = tot_r = 0.0
        for key, path in csvs.items():
            syn = cli_trial(SRC, _mix_argv(*key, args.seed))["process"]
            rep = cli_trial(
                SRC, _mix_argv(*key, args.seed) + ["--operator", "replay", "--master", path]
            )["process"]
            tot_s, tot_r = tot_s + syn, tot_r + rep
            print(f"{key[0]:<12}{key[1]:>5.0f}ms{syn:>13.1f}{rep:>10.1f}{(syn - rep) / syn:>9.0%}")
        print(f"{'whole mix':<19}{tot_s:>13.1f}{tot_r:>10.1f}{(tot_s - tot_r) / tot_s:>9.0%}"
              "  (the operator's own share of a synthetic trial's process wall)")  # fmt: skip
        return 0


def _ab_replay(args, before: Path, after: Path, commit: str, csvs: dict) -> int:
    b0, a0 = bare_rate(before), bare_rate(after)
    print(f"replay A/B: before = {commit[:7]}, after = this tree; {args.repeats} alternating "
          f"rounds of fresh processes; bare mj_step {b0['rate']:.0f} (before's scene) and "
          f"{a0['rate']:.0f} (after's) steps/s")  # fmt: skip
    walls = {key: {"b": [], "a": []} for key in csvs}
    same = True
    for k in range(args.repeats):
        for key, path in csvs.items():
            argv = _mix_argv(*key, args.seed) + ["--operator", "replay", "--master", path]
            order = (("b", before), ("a", after)) if k % 2 == 0 else (("a", after), ("b", before))
            got = {tag: cli_trial(src, argv) for tag, src in order}
            same &= got["a"]["record"] == got["b"]["record"]
            for tag in "ab":
                walls[key][tag].append(got[tag]["process"])
    tb = [sum(w["b"][i] for w in walls.values()) for i in range(args.repeats)]
    ta = [sum(w["a"][i] for w in walls.values()) for i in range(args.repeats)]
    for key, w in walls.items():
        mb, ma = statistics.median(w["b"]), statistics.median(w["a"])
        print(
            f"{key[0]:<12}{key[1]:>5.0f}ms  before {mb:6.1f} s  after {ma:6.1f} s  {mb / ma:5.2f}x"
        )
    mb, ma = statistics.median(tb), statistics.median(ta)
    print(f"whole mix: before {mb:.1f} s, after {ma:.1f} s: {mb / ma:.2f}x (medians of the rounds)")
    print("records: identical on both trees (every field but wall time and machine)" if same
          else "records DIFFER between the trees")  # fmt: skip
    return 0 if same else 1


def single(args) -> int:
    """The mix once on this tree."""
    src = SRC
    print(f"bare mj_step: {bare_rate(src)['rate']:.0f} steps/s (this tree's scene)")
    print(
        f"{'scenario':<12}{'delay':>7}{'done':>6}{'sim s':>8}{'wall s':>8}{'x real':>8}{'error':>7}"
        "  errors by kind"
    )
    for s, d in MIX:
        r = trial(src, s, d, args.seed)
        print(
            f"{s:<12}{d:>5.0f}ms{str(r['completed']):>6}{r['sim']:>8.1f}{r['wall']:>8.1f}"
            f"{r['sim'] / r['wall']:>8.1f}{r['error']:>7}  {r['kinds']}",
            flush=True,
        )
    return 0


@contextlib.contextmanager
def checkout(rev: str):
    """``rev`` (a commit, tag or branch) checked out in a temporary git work tree: yields its full
    commit and the tree's path, and removes the tree after. A bad ``rev`` is the one-line error."""
    root = _root()
    out = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "--verify", "--quiet", rev + "^{commit}"],
        capture_output=True,
        text=True,
        check=False,
    )
    if out.returncode != 0:
        fail(f"--against={rev!r} is invalid: expected a commit of this repository")
    commit = out.stdout.strip()
    with tempfile.TemporaryDirectory(prefix="telescale-ab-") as tmp:
        tree = Path(tmp) / "before"
        subprocess.run(
            ["git", "-C", str(root), "worktree", "add", "--detach", "-q", str(tree), commit],
            check=True,
        )
        try:
            yield commit, tree
        finally:
            subprocess.run(
                ["git", "-C", str(root), "worktree", "remove", "--force", str(tree)], check=False
            )


def against(args) -> int:
    """A/B against args.against in one run."""
    with checkout(args.against) as (commit, tree):
        return _ab(args, tree / "src", SRC, commit)


def _ab(args, before: Path, after: Path, commit: str) -> int:
    b0, a0 = bare_rate(before), bare_rate(after)
    print(
        f"before = {commit[:7]}, after = this tree; {args.repeats} alternating repeats, "
        f"{args.jobs} job(s), {os.cpu_count()} cores"
    )
    print(
        f"bare mj_step (scripted transfer replay): before's scene {b0['rate']:.0f} steps/s, "
        f"after's scene {a0['rate']:.0f} steps/s"
    )
    walls: dict[tuple[str, float], dict[str, list[float]]] = {t: {"b": [], "a": []} for t in MIX}
    rows: dict[tuple[str, float], dict[str, dict]] = {}
    pool = ThreadPoolExecutor(max_workers=args.jobs)
    for k in range(args.repeats):
        for s, d in MIX:
            order = (("b", before), ("a", after)) if k % 2 == 0 else (("a", after), ("b", before))
            futs = [(tag, pool.submit(trial, src, s, d, args.seed)) for tag, src in order]
            for tag, f in futs:
                r = f.result()
                walls[(s, d)][tag].append(r["wall"])
                rows.setdefault((s, d), {})[tag] = r
            w = walls[(s, d)]
            print(
                f"  repeat {k + 1}: {s:<11}{d:>4.0f} ms  before {w['b'][-1]:6.1f} s  "
                f"after {w['a'][-1]:6.1f} s",
                file=sys.stderr,
                flush=True,
            )
    pool.shutdown()
    print(
        f"\n{'trial':<12}{'delay':>7}{'before s':>10}{'after s':>9}{'ratio':>7}"
        f"{'sim b/a':>13}{'error b/a':>11}"
    )
    tb, ta = [0.0] * args.repeats, [0.0] * args.repeats
    for s, d in MIX:
        w = walls[(s, d)]
        for i in range(args.repeats):
            tb[i] += w["b"][i]
            ta[i] += w["a"][i]
        mb, ma = statistics.median(w["b"]), statistics.median(w["a"])
        rb, ra = rows[(s, d)]["b"], rows[(s, d)]["a"]
        print(
            f"{s:<12}{d:>5.0f}ms{mb:>10.1f}{ma:>9.1f}{mb / ma:>6.2f}x"
            f"{rb['sim']:>7.1f}/{ra['sim']:<5.1f}{rb['error']:>6}/{ra['error']:<4}"
        )
    mb, ma = statistics.median(tb), statistics.median(ta)
    print(f"{'whole mix':<19}{mb:>10.1f}{ma:>9.1f}{mb / ma:>6.2f}x")
    print("(medians of the repeats; sim and error from the last repeat: the same each repeat)")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse and run."""
    p = Parser(prog="telescale bench", description="Benchmark headless trials (optionally A/B).")
    p.add_argument("--against", default=None, metavar="REV", help="A/B against this commit")
    p.add_argument("--repeats", type=positive_int, default=3, help="alternating runs (A/B)")
    p.add_argument(
        "--jobs", type=positive_int, default=1, help="1: one trial at a time; 2: before and after"
    )
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument(
        "--replay",
        action="store_true",
        help="time replays of the mix's recorded master commands (a workload fixed whatever the "
        "operator model does)",
    )
    args = p.parse_args(argv)
    if args.jobs > 2:
        fail(f"--jobs={args.jobs} is invalid: expected 1 or 2 (one before and one after)")
    if args.replay:
        return replay(args)
    return against(args) if args.against else single(args)


if __name__ == "__main__":
    sys.exit(main())
