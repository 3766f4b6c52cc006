"""Usage: python scripts/pool_effects.py FOLDER --fields caution[,sigma_depth,...] [--out FILE]

What the drawn fields did in a pool or validation draw (a folder with pool.jsonl and pool.json,
or validation.jsonl and validation.json): each constant-scale cell's mean error and time
regressed on the fields (each on its drawing scale, log for a lognormal and logit for a beta,
standardised within the draw), so each coefficient is the change per standard deviation of that
field among these people, +- its standard error; and each cell's mean in the halves below and
above each field's median. A field drawn with a share of people at 0 reads as two columns:
being at 0 rather than above it, and per sd among those above 0 (halves: at 0 and above 0). A
markdown table on stdout, or written to --out. A pool that draws a field widely (as pool 7 the
perception noises and pool 8 the post-error slowing) is read with it.
"""

from __future__ import annotations

import sys

from telescale.errors import TelescaleError
from telescale.tools.cli import Parser, check_outputs, fail


def _table(effects: dict) -> str:
    fields, at_zero = effects["fields"], effects["at_zero"]

    def column(k: str) -> str:
        field = k.removesuffix(":zero")
        if field != k:
            return f"{field} at 0 (vs above)"
        return f"per sd of {k}" + (" above 0" if k in at_zero else "")

    head = " | ".join(column(k) for k in effects["columns"])
    halves = " | ".join(
        f"{k}: at 0 / above 0" if k in at_zero else f"{k}: lower / upper half" for k in fields
    )
    lines = [
        f"{effects['people']} complete participants; each field standardised on its drawing "
        "scale (log, logit) within the draw (a field with people at 0: at 0 or not, and per sd "
        "among those above 0); least squares on all fields at once, +- one standard error.",
        "",
        f"| cell | mean | {head} | {halves} |",
        "|---|---|" + "---|" * (len(effects["columns"]) + len(fields)),
    ]
    for name, c in effects["cells"].items():
        eff = " | ".join(f"{b:+.2f} +- {se:.2f}" for b, se in c["effects"].values())
        hv = " | ".join(f"{lo:.2f} / {hi:.2f}" for lo, hi in c["halves"].values())
        lines.append(f"| {name} | {c['mean']:.2f} | {eff} | {hv} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Read the draw, regress, print or write the table."""
    p = Parser(prog="pool_effects.py", description="What the drawn fields did in a draw.")
    p.add_argument("folder", metavar="FOLDER", help="a pool or validation folder")
    p.add_argument("--fields", required=True, help="comma-separated drawn fields, e.g. caution")
    p.add_argument("--out", default=None, metavar="FILE", help="write the table here (markdown)")
    args = p.parse_args(argv)
    fields = [f for f in args.fields.split(",") if f]
    if not fields or len(set(fields)) != len(fields):
        fail(f"--fields={args.fields!r} is invalid: expected distinct comma-separated fields")
    try:
        from telescale.calibrate import field_effects, read_draw
        from telescale.io import atomic_path

        check_outputs(out=args.out)
        records, population = read_draw(args.folder, "FOLDER")
        text = _table(field_effects(records, population, fields))
        if args.out:
            with atomic_path(args.out, ".md") as tmp, open(tmp, "w") as f:
                f.write(text)
            print(args.out)
        else:
            print(text, end="")
    except TelescaleError as e:
        fail(str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
