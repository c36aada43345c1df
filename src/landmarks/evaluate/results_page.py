"""The results page and the README's answer: every figure they cite comes from a stage's output, none is typed.

:func:`page_facts` reduces each dataset's ``scores.json``, ``stats.json`` and studies (``studies/<name>.json``) to
the few numbers the answer states; :func:`answer_markdown` writes the answer from those facts alone (so a test can
regenerate the README's block from the committed facts file); :func:`page_markdown` writes the whole page: the
answer, then per dataset the baselines, the comparisons by condition, the studies' tables and the report's
Tables 1-3 (taken from the report stage's own Markdown). :func:`replace_block` puts the answer between the
README's markers.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Mapping

BEGIN = "<!-- answer: begin"
END = "<!-- answer: end -->"
# The report's sections the page carries over, by the start of their heading.
REPORT_SECTIONS = ("Table 1", "Table 2", "By condition")
TIMING_SECTIONS = ("Table 3",)


@dataclass(frozen=True)
class DatasetResults:
    """What the stages wrote for one dataset (any part may be missing: a page shows what exists)."""

    name: str
    scores: Mapping[str, Mapping] = field(default_factory=dict)      # scores.json
    stats: Mapping = field(default_factory=dict)                      # stats.json
    studies: Mapping[str, Mapping] = field(default_factory=dict)      # studies/<name>.json
    studies_md: Mapping[str, str] = field(default_factory=dict)       # studies/<name>.md
    report_md: str | None = None                                      # report.md
    timing_md: str | None = None                                      # timing.md


def markdown_section(text: str | None, heading_start: str) -> str | None:
    """The ``## `` section of ``text`` whose heading starts with ``heading_start``, heading line included, up to the
    next heading of the same or a higher level; None when there is none."""
    if not text:
        return None
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("## ") and line[3:].startswith(heading_start):
            end = next((j for j in range(i + 1, len(lines)) if re.match(r"#{1,2} ", lines[j])), len(lines))
            return "\n".join(lines[i:end]).rstrip() + "\n"
    return None


def replace_block(text: str, block: str) -> str:
    """``text`` with everything between its answer markers replaced by ``block``; ValueError without markers."""
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"no answer block: the markers {BEGIN!r} ... {END!r} are missing")
    head_end = text.index("\n", start) + 1
    return text[:head_end] + block.rstrip() + "\n" + text[end:]


def read_block(text: str) -> str:
    """What lies between the answer markers of ``text``."""
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"no answer block: the markers {BEGIN!r} ... {END!r} are missing")
    return text[text.index("\n", start) + 1:end]


def _num(x, fmt: str = ".1f") -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def _pct(x) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f} %"


def _round(x, digits: int = 6):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(float(x), digits)


def _interval(node: Mapping | None) -> dict | None:
    return None if not node else {k: _round(node[k]) for k in ("estimate", "low", "high")}


def _is_baseline(combination: str, baseline_method: str) -> bool:
    return combination.split("-", 1)[0] == baseline_method


def _condition_facts(panel: Mapping, strongest: str, baseline_method: str) -> dict:
    """One condition of the versus_baseline study: its baselines and its best landmark combination."""
    rows = {r["combination"]: r for r in panel["rows"]}
    baselines = {name: {"mean_px": _round(r["mean_error_px"]), "failure_rate": _round(r["failure_rate"])}
                 for name, r in rows.items() if _is_baseline(name, baseline_method)}
    landmark = [r for name, r in rows.items() if not _is_baseline(name, baseline_method)
                and r.get("mean_error_px") is not None]
    best = None
    if landmark:
        r = min(landmark, key=lambda r: r["mean_error_px"])
        versus = r.get("versus", {}).get(strongest, {})
        best = {"combination": r["combination"], "mean_px": _round(r["mean_error_px"]),
                "failure_rate": _round(r["failure_rate"]), "sd_over_seeds": _round(r.get("sd_over_seeds")),
                "minus_strongest": _interval(versus.get("difference_px")),
                "p_holm": _round((versus.get("wilcoxon") or {}).get("p_adjusted"), 6),
                "better_in": versus.get("better_in"), "same_as_strongest": _round(versus.get("same_estimate"))}
    return {"n_pairs": panel["n_pairs"], "n_places": panel["n_places"], "baselines": baselines, "best_landmark": best}


def _ceiling_facts(ceiling: Mapping, strongest: str, sift: str) -> dict:
    """condition -> the best of the ceiling's combinations (the world's own landmarks) on it."""
    out: dict[str, dict] = {}
    combos = {k: v for k, v in ceiling.get("combinations", {}).items() if not k.startswith(strongest.split("-")[0])}
    conditions = sorted({c for v in combos.values() for c in v})
    for condition in conditions:
        cells = {k: v[condition] for k, v in combos.items() if condition in v}
        name, cell = min(cells.items(), key=lambda kv: kv[1]["mean_error_px"])
        minus = cell.get("minus", {})
        sift_mean = ceiling["combinations"].get(sift, {}).get(condition, {}).get("mean_error_px")
        out[condition] = {"combination": name, "mean_px": _round(cell["mean_error_px"]),
                          "failure_rate": _round(cell["failure_rate"]),
                          "minus_strongest": _interval(minus.get(strongest)),
                          "ratio_to_sift": _round(cell["mean_error_px"] / sift_mean) if sift_mean else None}
    return out


def _detector_facts(labels: Mapping) -> dict:
    """method -> its detectors' share of detected area on static structure and instance recall (all images, the
    mean over seeds), and the same for its masks."""
    out = {}
    for method, node in sorted(labels.get("methods", {}).items()):
        seeds = [v["all"] for v in node.get("detector", {}).values() if v.get("all")]
        masks = (node.get("masks") or {}).get("all")
        out[method] = {
            "detector_on_static": _round(sum(s["on_static"] for s in seeds) / len(seeds)) if seeds else None,
            "detector_recall": _round(sum(s["recall"] for s in seeds) / len(seeds)) if seeds else None,
            "masks_on_static": _round(masks["on_static"]) if masks else None,
            "masks_recall": _round(masks["recall"]) if masks else None}
    return out


def verdict_line(report_md: str | None) -> str | None:
    """The report's verdict sentence (its line that starts with ``Verdict:``)."""
    for line in (report_md or "").splitlines():
        if line.startswith("Verdict:"):
            return line[len("Verdict:"):].strip()
    return None


def page_facts(datasets: list[DatasetResults], *, strongest: str, sift: str) -> dict:
    """The numbers the answer states, per dataset, from its stages' outputs (JSON-ready, rounded to 6 digits so
    that the committed file reads as a diff)."""
    baseline_method = strongest.split("-", 1)[0]
    out = {"strongest": strongest, "sift": sift, "datasets": {}}
    for d in datasets:
        versus = d.studies.get("versus_baseline", {})
        facts = {"seeds": list(d.stats.get("seeds") or versus.get("seeds") or []),
                 "threshold_px": versus.get("failure_px"), "reference_width": versus.get("reference_width"),
                 "verdict": verdict_line(d.report_md),
                 "conditions": {p["condition"]: _condition_facts(p, strongest, baseline_method)
                                for p in versus.get("conditions", [])},
                 "not_aligned": len(versus.get("missing", []))}
        if "ceiling" in d.studies:
            facts["ceiling"] = _ceiling_facts(d.studies["ceiling"], strongest, sift)
        if "detector_labels" in d.studies:
            facts["detectors"] = _detector_facts(d.studies["detector_labels"])
        out["datasets"][d.name] = facts
    return out


def _cell(node: Mapping | None) -> str:
    if not node:
        return "n/a"
    sd = f" (sd {node['sd_over_seeds']:.2f})" if node.get("sd_over_seeds") is not None else ""
    return f"{_num(node['mean_px'], '.2f')}{sd} px / {_pct(node['failure_rate'])}"


def _ci(node: Mapping | None) -> str:
    if not node or node.get("estimate") is None:
        return "n/a"
    return f"{node['estimate']:+.2f} [{node['low']:+.2f}, {node['high']:+.2f}]"


def _standing(best: Mapping | None) -> str:
    """below / above / within: where the best landmark combination's interval against the strongest lies."""
    iv = (best or {}).get("minus_strongest")
    if not iv or iv.get("low") is None:
        return "untested"
    return "better" if iv["high"] < 0 else "worse" if iv["low"] > 0 else "no difference shown"


def _same(best: Mapping, strongest: str) -> str:
    """Where the best landmark combination mostly repeats the strongest baseline's answer, say how often: its
    landmarks then changed little, and a tie with the baseline is no evidence for them."""
    same = best.get("same_as_strongest")
    return "" if same is None else f"; on {_pct(same)} of pairs the same estimate as `{strongest}`"


def answer_markdown(facts: Mapping, *, link: bool = True) -> str:
    """The README's answer, from :func:`page_facts`' output alone; ``link``: end with a link to the page."""
    strongest, sift = facts["strongest"], facts["sift"]
    cells = [(name, cond, c) for name, d in facts["datasets"].items() for cond, c in d["conditions"].items()]
    standings = [_standing(c["best_landmark"]) for _, _, c in cells]
    counts = {s: standings.count(s) for s in ("better", "no difference shown", "worse")}
    lines = [f"**Against the strongest baseline, `{strongest}`, the best landmark combination is better on "
             f"{counts['better']} of {len(cells)} (dataset, pairs) panels, worse on {counts['worse']}, and no "
             f"difference is shown on {counts['no difference shown']}** (mean error; the difference's 95 % "
             "bootstrap interval resampling places against 0).", ""]
    lines += [f"| dataset: pairs | n | `{strongest}` | `{sift}` | best landmark combination | minus `{strongest}` "
              f"[95 % CI] px | ceiling: the world's own landmarks |", "|---|---|---|---|---|---|---|"]
    for name, cond, c in cells:
        best, ceiling = c["best_landmark"], facts["datasets"][name].get("ceiling", {}).get(cond)
        best_cell = "none aligned" if not best else f"`{best['combination']}` {_cell(best)}{_same(best, strongest)}"
        ceiling_cell = "-" if not ceiling else (f"`{ceiling['combination']}` {_cell(ceiling)} "
                                                f"({_ci(ceiling['minus_strongest'])})")
        lines.append(f"| {name}: {cond} | {c['n_pairs']} | {_cell(c['baselines'].get(strongest))} | "
                     f"{_cell(c['baselines'].get(sift))} | {best_cell} | {_ci((best or {}).get('minus_strongest'))} | "
                     f"{ceiling_cell} |")
    lines.append("")
    for name, d in facts["datasets"].items():
        seeds = ", ".join(str(s) for s in d["seeds"]) or "none"
        note = f"{name}: training seeds {seeds}; failure: error over {_num(d['threshold_px'], '.0f')} px at " \
               f"{_num(d['reference_width'], '.0f')} px wide"
        if d.get("not_aligned"):
            note += f"; {d['not_aligned']} combinations of the roster not aligned in these results"
        if d.get("verdict"):
            note += f"; the report's verdict: {d['verdict'].rstrip('.')}"
        lines.append(f"- {note}.")
        for method, det in (d.get("detectors") or {}).items():
            if det["detector_on_static"] is not None:
                lines.append(f"  - `{method}`'s detector puts {_pct(det['detector_on_static'])} of its detected area "
                             f"on the world's static structure and finds {_pct(det['detector_recall'])} of its "
                             f"instances (its masks: {_pct(det['masks_on_static'])}, {_pct(det['masks_recall'])}).")
    if link:
        lines += ["", "Every figure: [docs/results.md](docs/results.md), written by `python -m stages.results_page`."]
    return "\n".join(lines) + "\n"


def page_markdown(facts: Mapping, datasets: list[DatasetResults]) -> str:
    """The results page: the answer, then per dataset its verdict, the studies' tables and the report's Tables 1-3."""
    parts = ["# Results", "",
             "Written by `python -m stages.results_page` from the stages' outputs under `results/` (the "
             "`results_page` stage of `dvc.yaml`); do not edit. Every number here is a stage's output.", "",
             "## The answer", "", answer_markdown(facts, link=False), ""]
    for d in datasets:
        parts += [f"## {d.name}", ""]
        if verdict_line(d.report_md):
            parts += [f"Verdict of the report (`results/{d.name}/report.md`): {verdict_line(d.report_md)}", ""]
        for study, md in d.studies_md.items():
            parts += [_demoted(md, f"{d.name}: {study} (`results/{d.name}/studies/{study}.md`)", levels=2), ""]
        for heading in REPORT_SECTIONS:
            section = markdown_section(d.report_md, heading)
            if section:
                parts += [_demoted(section), ""]
        for heading in TIMING_SECTIONS:
            section = markdown_section(d.timing_md, heading)
            if section:
                parts += [_demoted(section), ""]
    return "\n".join(parts).rstrip() + "\n"


def _demoted(md: str, title: str | None = None, levels: int = 1) -> str:
    """``md`` with its headings ``levels`` down (under the dataset's ``##``); its first ``#`` heading replaced by
    ``title`` when given."""
    lines = md.strip().splitlines()
    if title is not None and lines and lines[0].startswith("# "):
        lines[0] = f"# {title}"
    return "\n".join(("#" * levels + line) if line.startswith("#") else line for line in lines)
