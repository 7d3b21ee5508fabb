"""``summary.md`` and ``sweep.png`` of the Simulation 2 parameter sweep (:mod:`sims.franka.sweep`).

The table lists every run in grid order; distances in cm (body referee: coal on the URDF collision bodies
and the block), min h over the imposed steps (dimensionless), CBF violations = imposed pair-steps where the
realized ḣ + γh < −1e-3 (1 + |h|) (:mod:`sims.cbf_condition`), relaxed = steps where the hard QP was
infeasible, step = median controller step [ms].

The *best honest setting* (:func:`best`): among the runs where no body touches, those with h ≥ 0 at every
imposed step if any has it, then the fewest realized-condition violations, then the fewest relaxed steps,
then the largest clearance; if every run has a contact, the summary names the shallowest one
(:func:`shallowest`) instead. The figure: min distance of any body vs κ, one panel per τ, one line per
(padding, trigger, γ); a filled marker is a run with every body clear, a cross a run with contact.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from runtime.errors import InvalidParameterError

COLUMNS = ("padding", "trigger", "κ", "γ", "τ", "δ", "every body clear", "closest body (min, cm)",
           "block (cm)", "min h imposed", "negative activations", "CBF violations / imposed (min, 1/s)",
           "relaxed", "final error (cm)", "step p50 (ms)")


def _ok(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in records if "error" not in r]


def best(records: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The best honest setting (module docstring), or None if every run has a contact."""
    clear = [r for r in _ok(records) if not r["collided"]]
    nonneg = [r for r in clear if r["min_h_imposed"] is None or r["min_h_imposed"] >= 0.0]
    pool = nonneg or clear
    if not pool:
        return None
    return min(pool, key=lambda r: (r["cbf_violations"], r["relaxed_steps"], -r["min_distance"]))


def shallowest(records: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The run whose closest body came nearest to staying clear (largest min distance), or None."""
    ok = _ok(records)
    return max(ok, key=lambda r: r["min_distance"]) if ok else None


def _f(v: float | None, fmt: str) -> str:
    return "–" if v is None else format(v, fmt)


def row(r: dict[str, Any]) -> list[str]:
    """The table cells of one record (module docstring)."""
    head = [r["padding"], r["trigger"], f"{r['kappa']:g}", f"{r['gamma']:g}", f"{r['tau']:g}"]
    if "error" in r:
        return head + ["–", f"error: {r['error'][:60]}"] + ["–"] * (len(COLUMNS) - 7)
    return head + [
        f"{r['delta']:.3g}", "**yes**" if not r["collided"] else "no",
        f"{r['closest_body']} ({100 * r['min_distance']:+.2f})", f"{100 * r['min_distance_block']:+.2f}",
        _f(r["min_h_imposed"], "+.3f"), str(r["negative_activations"]),
        f"{r['cbf_violations']} / {r['cbf_imposed_steps']} ({_f(r['cbf_min_realized'], '.3g')})",
        str(r["relaxed_steps"]), f"{100 * r['final_tracking_error']:.1f}",
        _f(None if r["step_p50_us"] is None else r["step_p50_us"] / 1000, ".2f")]


def _brief(r: dict[str, Any]) -> str:
    return (f"(closest {r['closest_body']} {100 * r['min_distance']:+.2f} cm, min h imposed "
            f"{_f(r['min_h_imposed'], '+.3f')}, {r['cbf_violations']} CBF violations, {r['relaxed_steps']} "
            "relaxed steps)")


def summary(records: Sequence[dict[str, Any]], *, grid: str, wall_time_s: float, workers: int) -> str:
    """The Markdown of ``summary.md``."""
    if not records:
        raise InvalidParameterError("records must not be empty", records=list(records))
    ok = _ok(records)
    fixed = ok[0] if ok else {}
    clear = [r for r in ok if not r["collided"]]
    lines = [
        "# Simulation 2: paper-parameter sweep (issue 9 item 5)", "",
        f"Grid `{grid}`, {len(records)} runs ({len(records) - len(ok)} errors), {wall_time_s:.0f} s wall "
        f"on {workers} worker(s). δ = the padding's own containment offset (ln 6/κ uniform, 0 weighted); "
        f"fixed at the shipped values: h_margin {fixed.get('h_margin', '?')}, hull_tol "
        f"{fixed.get('hull_tol', '?')}, every body guarded, 1 kHz, {fixed.get('duration', '?')} s, shipped "
        "scene, QP weights, box and slack costs.", "",
        f"**Every body clear in {len(clear)} of {len(ok)} runs.**",
    ]
    b = best(records)
    if b is None:
        lines.append("**No paper-parameter setting keeps every body clear.**")
        s = shallowest(records)
        if s is not None:
            lines.append(f"Shallowest contact: {s['name']} {_brief(s)}.")
    else:
        lines.append(f"Best honest setting: {b['name']} {_brief(b)}.")
    lines += ["", "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(row(r)) + " |" for r in records]
    return "\n".join(lines) + "\n"


def figure(records: Sequence[dict[str, Any]], path: Path) -> Path:
    """``sweep.png`` (module docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = _ok(records)
    taus = sorted({r["tau"] for r in ok}) or [0.0]
    gammas = sorted({r["gamma"] for r in ok})
    combos = sorted({(r["padding"], r["trigger"]) for r in ok})
    colors = {g: f"C{i}" for i, g in enumerate(gammas)}
    styles = {c: s for c, s in zip(combos, ("-", "--", ":", "-."), strict=False)}
    shapes = {c: s for c, s in zip(combos, ("o", "s", "^", "D"), strict=False)}
    fig, axes = plt.subplots(1, len(taus), figsize=(4.2 * len(taus), 3.8), sharey=True, squeeze=False)
    for ax, tau in zip(axes[0], taus, strict=True):
        for c in combos:
            for g in gammas:
                rs = sorted((r for r in ok if r["tau"] == tau and r["gamma"] == g
                             and (r["padding"], r["trigger"]) == c), key=lambda r: r["kappa"])
                if not rs:
                    continue
                k = [r["kappa"] for r in rs]
                d = [100 * r["min_distance"] for r in rs]
                ax.plot(k, d, styles[c], color=colors[g], lw=1, label=f"{c[0]}, {c[1]}, γ = {g:g}")
                for kk, dd, r in zip(k, d, rs, strict=True):
                    ax.plot(kk, dd, "x" if r["collided"] else shapes[c], color=colors[g], ms=6,
                            mfc=colors[g] if not r["collided"] else "none")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("κ")
        ax.set_title(f"τ = {tau:g} 1/m")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("min distance, any body [cm] (x = contact)")
    labelled: dict[str, Any] = {}
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            labelled.setdefault(lab, h)
    fig.legend(list(labelled.values()), list(labelled), fontsize=7, loc="center left",
               bbox_to_anchor=(1.0, 0.5), frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def write_report(records: Sequence[dict[str, Any]], out: Path, *, grid: str, wall_time_s: float,
                 workers: int) -> list[Path]:
    """Write ``summary.md`` and ``sweep.png`` into ``out``; returns their paths."""
    md = out / "summary.md"
    md.write_text(summary(records, grid=grid, wall_time_s=wall_time_s, workers=workers))
    return [md, figure(records, out / "sweep.png")]
