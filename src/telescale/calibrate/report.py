"""The fit's report (calibration.md): fit quality, predictions against the paper, the cross-check and the draw check."""

from __future__ import annotations

import os

from telescale.calibrate.loss import (
    _LOSS_WORDS,
    DRAW_PEOPLE,
    RATIO_FLOOR,
    draw_chance,
    ratio_chance,
)
from telescale.calibrate.units import _ZERO


def write_report(report: dict, out_dir: str) -> str:
    """Write calibration.md (fit quality, predicted vs paper) into out_dir; return its path."""
    from telescale.io import atomic_path

    reweighted = report.get("method") == "reweighted"
    if reweighted:
        draws = ", ".join(f"{n} from {name!r}" for name, n in report["draws"])
        head = [
            f"Simulated people: {report['pool_participants']} ({draws}), each in the six "
            "constant-scale conditions. Method: importance reweighting (the draws read as one "
            "sample of their populations' mixture): a population's outcome is the weighted mean "
            "of what these people did, with no model between. Effective participants at the "
            f"fit: {report['ess']:.1f} (at the starting population: {report['ess_starting']:.1f}).",
        ]
    else:
        head = [
            f"Pool: {report['pool_participants']} participants from the proposal population, "
            "each in the six constant-scale conditions.",
        ]
    lines = [
        "# Population calibration",
        "",
        *head,
        "",
        "Fitted on those conditions only; positional and velocity scaling are predictions of "
        "the study.",
        "",
        f"Loss ({_LOSS_WORDS[report.get('loss_kind', 'se')]}, plus prior): {report['loss']:.2f}",
        "",
        "## Fitted centres",
        "",
        "| parameter | starting | fitted |",
        "|---|---|---|",
    ]
    for k, v in report["centres"].items():
        name = f"{k.removesuffix(_ZERO)}: share of people at 0" if k.endswith(_ZERO) else k
        lines.append(f"| {name} | {v['starting']:.4g} | {v['fitted']:.4g} |")
    if reweighted:
        lines += [
            "",
            "## Reweighted: population mean ± sd (standard error of the mean) beside the paper",
            "",
            f"| condition | starting population | fitted population | paper | a draw of "
            f"{DRAW_PEOPLE} in band |",
            "|---|---|---|---|---|",
        ]
        everything = 1.0
        for k, v in report["predicted"].items():
            s, f, p = v["starting"], v["fitted"], v["paper"]
            chance = draw_chance(f[0], f[1], f[2], p[0], p[1])
            everything *= chance
            lines.append(
                f"| {k} | {s[0]:.3g} ± {s[1]:.3g} ({s[2]:.2g}) | {f[0]:.3g} ± {f[1]:.3g} "
                f"({f[2]:.2g}) | {p[0]:.3g} ± {p[1]:.3g} | {100 * chance:.0f} % |"
            )
        lines += [
            "",
            f"Last column: the chance that a fresh draw of {DRAW_PEOPLE} people from the fitted "
            "population lands the cell in its band, if the fit's prediction is right within its "
            "standard error (the draw's mean taken as normal; the in-sample prediction flatters "
            f"itself, see the cross-check). All twelve at once: {100 * everything:.0f} % "
            "(cells taken as independent).",
        ]
        pr = report["predicted"]
        if "c=0.2 750 ms error" in pr and "c=0.2 0 ms error" in pr:
            ratio = ratio_chance(
                pr["c=0.2 750 ms error"]["fitted"], pr["c=0.2 0 ms error"]["fitted"]
            )
            lines[-1] += (
                f" The c = 0.2 750/0 ms ratio at least {RATIO_FLOOR:g}: {100 * ratio:.0f} %; "
                f"all twelve and the ratio: {100 * everything * ratio:.0f} %."
            )
        if report.get("joint_chance"):
            j = report["joint_chance"]
            lines[-1] += (
                f" Resampled instead (draws of {DRAW_PEOPLE} of the pool's people by their "
                "weights, whole people, so the cells keep their correlation and tails; the "
                "weights' noise by a Bayesian bootstrap): all twelve at once "
                f"{100 * j['all']:.0f} %, and the ratio too {100 * j['all_and_ratio']:.0f} %."
            )
        if report.get("must_hold_chance"):
            parts = [
                f"{n} people: near the paper {100 * c['near']:.0f} %, the fit predicting it "
                f"{100 * c['predicts']:.0f} %, the ratio {100 * c['ratio']:.0f} %, all three "
                f"{100 * c['all']:.0f} %"
                for n, c in report["must_hold_chance"].items()
            ]
            lines[-1] += (
                " Every must-hold on these cells, resampled the same way (the fit's prediction "
                "within 15 % or two of the draw's standard errors of its mean, as the validation "
                "checks it; a draw without the tail has a low mean and a small sd, so that "
                "misses more often than one time in twenty even for a fit that is right): "
                + "; ".join(parts)
                + "."
            )
        if report.get("floors"):
            first = report["floors"][0]
            none = bool(first["misses"]) or not first["reached"]  # then the first is kept
            rule = (
                f"no floor's fit predicts every cell in its band; the first, {first['floor']:g}, "
                "is kept"
                if none
                else "the largest floor whose fit predicts every cell in its band, "
                f"{report['floor_chosen']:g}"
            )
            tried = "; ".join(
                f"{f['floor']}: "
                + (
                    ", ".join(f["misses"]) + " out of band"
                    if f["misses"]
                    else ("every cell in band" if f["reached"] else f"reaches only {f['ess']:.1f}")
                )
                for f in report["floors"]
            )
            lines += [
                "",
                f"How many people it leans on (`--min-ess auto`): {rule} (tried {tried}).",
            ]
        lines += [
            "",
            f"## What these people can reach (effective participants >= {report['min_ess']:g})",
            "",
            "The largest value any centres in the fit's box give each 750 ms error cell (and the",
            "c = 0.2 750/0 ms ratio), the other cells let go: an optimistic bound (the largest of",
            "noisy estimates) on what a refit of these centres could give. A paper value above it",
            "is beyond the operator's mechanisms, not the fit's.",
            "",
            "| quantity | reach | paper |",
            "|---|---|---|",
        ]
        for k, v in report["reach"].items():
            lines.append(f"| {k} | {v['reach']:.3g} | {v['paper']:.3g} |")
        if report.get("cross_check"):
            lines += _cross_check_lines(report["cross_check"], report["predicted"])
        if report.get("draw_check"):
            lines += _draw_check_lines(report["draw_check"])
    else:
        lines += [
            "",
            "## Surrogate: predicted population mean ± sd beside the paper",
            "",
            "| condition | starting population | fitted population | paper | surrogate LOO R^2 |",
            "|---|---|---|---|---|",
        ]
        for k, v in report["predicted"].items():
            s, f, p = v["starting"], v["fitted"], v["paper"]
            lines.append(
                f"| {k} | {s[0]:.3g} ± {s[1]:.3g} | {f[0]:.3g} ± {f[1]:.3g} | "
                f"{p[0]:.3g} ± {p[1]:.3g} | {report['cv_r2'][k]:.2f} |"
            )
    lines += [
        "",
        "The predictions are checked on a fresh draw from the fitted population",
        "(`scripts/validate_population.py`): its validation.md holds each cell to them.",
        "",
    ]
    path = os.path.join(out_dir, "calibration.md")
    with atomic_path(path, ".md") as tmp, open(tmp, "w") as f:
        f.write("\n".join(lines))
    return path


def _cross_check_lines(cc: dict, predicted: dict) -> list[str]:
    """calibration.md's section on :func:`cross_check`."""
    n0, n1 = cc["people"]
    lines = [
        "",
        f"## Cross-fitted check (halves of {n0} and {n1} people, seed {cc['seed']})",
        "",
        f"Each half fitted alone at >= {cc['min_ess']:g} effective people (reached "
        + " and ".join(f"{e:.1f}" for e in cc["ess_in"])
        + "), and predicted from the other half's people (effective "
        + " and ".join(f"{e:.1f}" for e in cc["ess_out"])
        + "), whose outcomes did not choose it. In sample is what a fit says of itself, out "
        "of sample what a fresh draw would measure; their difference is the winner's curse, at "
        "half the people (the full fit's is smaller). In band: out of sample, against the "
        "paper's acceptance band.",
        "",
        "| cell | paper | full fit | halves, in sample | halves, out of sample | "
        "out of sample, mean (se) | curse | in band |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, v in cc["cells"].items():
        ins = ", ".join(f"{x:.3g}" for x in v["in"])
        outs = ", ".join(f"{x:.3g}" for x in v["out"])
        lines.append(
            f"| {k} | {v['paper']:.3g} | {predicted[k]['fitted'][0]:.3g} | {ins} | {outs} | "
            f"{v['out_mean']:.3g} ({v['out_se']:.2g}) | {v['curse']:+.3g} | "
            f"{'yes' if v['out_in_band'] else '**no**'} |"
        )
    hits = sum(v["out_in_band"] for v in cc["cells"].values())
    lines += ["", f"Out of sample, {hits} of {len(cc['cells'])} cells lie in their band."]
    if min(cc["ess_out"]) < 5:
        lines += [
            "",
            "Out of sample the halves lean on fewer than five effective people: each half's fit "
            "lies where the other half's people are few, so these estimates are rough (their "
            "standard errors say how rough), and the curse they show is the warning.",
        ]
    return lines


def _draw_check_lines(dc: dict) -> list[str]:
    """calibration.md's section on :func:`draw_check`."""
    errors = [k for k in dc["lean"] if k.endswith(" error")]
    n = len(dc["draws"])
    lines = [
        "",
        f"## Each draw predicted from the others ({n} draws left out one at a time)",
        "",
        "No fit is chosen here: each draw's own population is predicted from every other "
        "draw's people and set beside what its people did, a test of the reweighting itself. "
        "Errors, predicted / drawn; effective people in the prediction.",
        "",
        "| draw | people | effective | " + " | ".join(k[: -len(" error")] for k in errors) + " |",
        "|---|---|---|" + "---|" * len(errors),
    ]
    for d in dc["draws"]:
        cells = " | ".join(
            f"{d['cells'][k]['predicted']:.3g} / {d['cells'][k]['drawn']:.3g}"
            + ("" if abs(d["cells"][k]["z"]) <= 2 else " **!**")
            for k in errors
        )
        lines.append(f"| {d['label']} | {d['people']} | {d['ess']:.0f} | {cells} |")
    lines += [
        "",
        "**!**: predicted and drawn more than two standard errors apart. Over the draws, each "
        "cell's mean difference (predicted less drawn, with its standard error) and how many "
        "draws lie within two standard errors:",
        "",
        "| cell | mean difference (se) | within 2 se |",
        "|---|---|---|",
    ]
    for k, v in dc["lean"].items():
        lines.append(f"| {k} | {v['mean']:+.3g} ({v['se']:.2g}) | {v['within_2se']} of {n} |")
    return lines
