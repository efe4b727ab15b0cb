"""The benchmark's output: markdown report (paper-style tables), CSV, JSON and Fig. 5 PNG."""

from __future__ import annotations

import colorsys
import csv
import json
import math
import os
import platform
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from PIL import Image, ImageDraw

from oval_ros.benchmark.episode import LIFELONG, STANDARD, RunSettings
from oval_ros.benchmark.methods import METHODS, describe_overrides
from oval_ros.benchmark.metrics import (
    FIG5_LAST_INDEX,
    BootstrapConfig,
    Estimate,
    by_goal_index,
    failure_counts,
    memory_summary,
    ordering_verdict,
    paired_difference,
    summarise,
    time_per_step,
)
from oval_ros.benchmark.pictures import FAILURES_DIR, picture_name
from oval_ros.benchmark.records import (
    FAILURE_CAUSES,
    TIMED_MODULES,
    WRONG_STOP,
    EpisodeRecord,
    csv_columns,
)

YES, NO = "✓", "×"
# Table II (lifelong) and Table IV (standard in the paper): (method, switches) rows.
TABLE_II = (("no-verification", (NO, YES, YES)), ("no-memory", (YES, NO, YES)),
            ("nearest-frontier", (YES, YES, NO)), ("oval", (YES, YES, YES)))
TABLE_IV = (("no-footprint", (NO, YES, YES)), ("no-distance", (YES, NO, YES)),
            ("no-semantic", (YES, YES, NO)), ("oval", (YES, YES, YES)))
TABLE_I = (("vlfm-like", (YES, NO)), ("goat-like", (NO, YES)), ("oval", (YES, YES)))
# One colour per series of a plot; as many as there are methods, so Fig. 5 of a run of every
# method never repeats one (series_colours extends it for larger plots).
PALETTE = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
           (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
           (0, 0, 0), (128, 0, 0))


def series_colours(count: int) -> list[tuple[int, int, int]]:
    """``count`` distinct colours: the palette, then evenly spaced hues, darker and more
    saturated than any palette colour, for plots with more series than the palette has."""
    extra = max(0, count - len(PALETTE))
    hues = [colorsys.hsv_to_rgb(k / extra, 0.9, 0.55) for k in range(extra)]
    return [*PALETTE[:count], *((round(255 * r), round(255 * g), round(255 * b))
                                for r, g, b in hues)]


@dataclass(frozen=True)
class RunInfo:
    """What the report header states about the run."""

    command: str
    machine: str
    wall_seconds: float
    workers: int
    settings: RunSettings
    worlds: int
    groups: int
    episodes: int
    failure_pictures: tuple[str, ...] = ()
    executor: str = "local"


def machine_description() -> str:
    """CPU, core count, OS and Python version of this machine."""
    cpu = platform.processor() or platform.machine()
    model = ""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return (f"{model or cpu}, {os.cpu_count()} CPUs, {platform.system()} "
            f"{platform.release()}, Python {sys.version.split()[0]}")


def _pct(e: Estimate) -> str:
    if math.isnan(e.mean):
        return "–"
    return f"{100 * e.mean:.1f} [{100 * e.low:.1f}, {100 * e.high:.1f}]"


def _select(records: Sequence[EpisodeRecord], method: str, setting: str
            ) -> list[EpisodeRecord]:
    return [r for r in records if r.method == method and r.setting == setting]


def _present(records: Sequence[EpisodeRecord]) -> tuple[list[str], list[str]]:
    methods = [m for m in METHODS if any(r.method == m for r in records)]
    settings = [s for s in (LIFELONG, STANDARD) if any(r.setting == s for r in records)]
    return methods, settings


def _switch_table(records: Sequence[EpisodeRecord], rows: Sequence[tuple[str, tuple[str, ...]]],
                  switch_names: Sequence[str], settings: Sequence[str], boot: BootstrapConfig
                  ) -> list[str]:
    head = " | ".join(switch_names)
    cols = " | ".join(f"{s} SR (%) | {s} SPL (%)" for s in settings)
    lines = [f"| method | {head} | {cols} |",
             "|" + "---|" * (1 + len(switch_names) + 2 * len(settings))]
    for method, marks in rows:
        cells = []
        for s in settings:
            sel = _select(records, method, s)
            if sel:
                summary = summarise(sel, boot)
                cells += [_pct(summary.sr), _pct(summary.spl)]
            else:
                cells += ["not run", "not run"]
        lines.append(f"| {method} | {' | '.join(marks)} | {' | '.join(cells)} |")
    return lines


def _signed(e: Estimate) -> str:
    return f"{100 * e.mean:+.1f} [{100 * e.low:+.1f}, {100 * e.high:+.1f}]"


def _expectations(records: Sequence[EpisodeRecord], boot: BootstrapConfig) -> list[str]:
    """The paper's orderings, judged by the paired SR difference: *holds* only where its
    paired interval lies above 0, *reversed* where below, else *not resolved*."""
    checks: list[tuple[str, str, str]] = [
        ("oval", "vlfm-like", LIFELONG), ("oval", "goat-like", LIFELONG)]
    for m, _ in TABLE_II[:-1]:
        checks.append(("oval", m, LIFELONG))
    for m, _ in TABLE_IV[:-1]:
        checks.append(("oval", m, STANDARD))
    lines = ["| expectation | setting | pairs | Δ SR (points) [paired 95 %] | McNemar p | "
             "Δ SPL (points) [paired 95 %] | verdict |", "|---|---|---|---|---|---|---|"]
    for a, b, setting in checks:
        ra, rb = _select(records, a, setting), _select(records, b, setting)
        if not ra or not rb:
            continue
        d = paired_difference(ra, rb, boot)
        lines.append(f"| {a} SR > {b} SR | {setting} | {d.pairs} | {_signed(d.sr)} | "
                     f"{d.mcnemar_p:.3g} | {_signed(d.spl)} | {ordering_verdict(d.sr)} |")
    return lines


def _paired_table(records: Sequence[EpisodeRecord], methods: Sequence[str],
                  settings: Sequence[str], boot: BootstrapConfig) -> list[str]:
    """Every method against oval on the same episodes."""
    lines = ["| method | setting | pairs | Δ SR vs oval (points) | oval only / method only | "
             "McNemar p | Δ SPL vs oval (points) |", "|---|---|---|---|---|---|---|"]
    for setting in settings:
        base = _select(records, "oval", setting)
        for m in methods:
            sel = _select(records, m, setting)
            if m == "oval" or not sel or not base:
                continue
            d = paired_difference(sel, base, boot)
            lines.append(f"| {m} | {setting} | {d.pairs} | {_signed(d.sr)} | "
                         f"{d.b_only} / {d.a_only} | {d.mcnemar_p:.3g} | {_signed(d.spl)} |")
    return lines


def _goal_bin(index: int) -> str:
    """Fig. 5's label of a goal index (0-based): "3", or "11+" for the pooled last bin."""
    return f"{index + 1}+" if index >= FIG5_LAST_INDEX else f"{index + 1}"


def _fmt(value: float, scale: float = 1.0, digits: int = 2) -> str:
    return "–" if math.isnan(value) else f"{scale * value:.{digits}f}"


def _memory_table(records: Sequence[EpisodeRecord], methods: Sequence[str]) -> list[str]:
    """Memory quality per method in the lifelong setting (evaluator's ground truth)."""
    lines = ["| method | entries | entries per seen object | entries per matched object | "
             "label purity (%) | recall (%) | wrong candidates (%) | wrong STOPs |",
             "|---|---|---|---|---|---|---|---|"]
    for m in methods:
        sel = _select(records, m, LIFELONG)
        if not sel:
            continue
        q = memory_summary(sel)
        lines.append(f"| {m} | {_fmt(q['mem_entries'], digits=1)} | "
                     f"{_fmt(q['mem_entries_per_seen_object'])} | "
                     f"{_fmt(q['mem_entries_per_matched_object'])} | "
                     f"{_fmt(q['mem_label_purity'], 100, 1)} | {_fmt(q['mem_recall'], 100, 1)} | "
                     f"{_fmt(q['wrong_candidate_share'], 100, 1)} | "
                     f"{failure_counts(sel)[WRONG_STOP]} |")
    return lines


def _category_table(records: Sequence[EpisodeRecord], methods: Sequence[str],
                    settings: Sequence[str]) -> list[str]:
    """Successes / episodes per goal category and method (first setting present)."""
    if not settings:
        return []
    setting = settings[0]
    goals = sorted({r.goal for r in records if r.setting == setting})
    lines = [f"## Successes by goal category ({setting})", "",
             "| goal | " + " | ".join(methods) + " |", "|" + "---|" * (1 + len(methods))]
    for goal in goals:
        cells = []
        for m in methods:
            sel = [r for r in _select(records, m, setting) if r.goal == goal]
            cells.append(f"{sum(r.success for r in sel)}/{len(sel)}" if sel else "–")
        lines.append(f"| {goal} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _number(value: float | None) -> str:
    return "–" if value is None else f"{value:.2f}"


def _failure_table(records: Sequence[EpisodeRecord], method: str) -> list[str]:
    """Every failed episode of ``method`` with its picture (see oval_ros.benchmark.pictures)."""
    failed = [r for r in records if r.method == method and not r.success]
    lines = [f"## Failed `{method}` episodes", "",
             "The last target's memory label and, for a verified STOP, its φ and C_i; each "
             "picture shows the trajectory, every goal instance and the last target.", "",
             "| setting | episode | goal | cause | end | target label | φ | C | picture |",
             "|" + "---|" * 9]
    for r in failed:
        lines.append(f"| {r.setting} | {r.episode_id} | {r.goal} | {r.failure} | "
                     f"{r.end_reason} | {r.target_label or '–'} | {_number(r.stop_phi)} | "
                     f"{_number(r.stop_confidence)} | "
                     f"[png]({FAILURES_DIR}/{picture_name(r)}) |")
    return [*lines, ""]


def render_markdown(records: Sequence[EpisodeRecord], info: RunInfo, figure: str | None,
                    boot: BootstrapConfig | None = None) -> str:
    """The whole report as markdown."""
    boot = boot or BootstrapConfig()
    methods, settings = _present(records)
    s = info.settings
    out = [
        "# Lifelong ObjectNav benchmark", "",
        f"- command: `{info.command}`",
        f"- machine: {info.machine}",
        f"- wall time: {info.wall_seconds / 60:.1f} min on {info.workers} worker(s), "
        f"{info.executor} executor",
        f"- data: {info.worlds} generated worlds, {info.groups} groups, up to "
        f"{info.episodes} episodes per (method, setting) (see 'Every method'); seed {s.seed}",
        f"- camera {s.width}x{s.height}, step budget {s.max_steps}, labeller noise scale "
        f"{s.noise}, vocabulary {s.vocabulary or 'packaged'}, lexicon "
        f"{s.lexicon or 'packaged'}; goals resolved by lexicon, spelling, embedding"
        f"{', WordNet' if s.wordnet else ' (no WordNet)'}"
        f"{f'; typed as wordings from {s.goal_wordings}' if s.goal_wordings else ''}",
        f"- SR and SPL in %, mean [95 % percentile-bootstrap interval, {boot.resamples} "
        f"resamples, seed {boot.seed}]", "",
        "## Table I — methods (cf. paper Table I lifelong, Table III standard)", "",
        *_switch_table(records, TABLE_I, ["open vocabulary", "lifelong memory"], settings,
                       boot), "",
        "## Table II — verify STOP / memory model / probability map ablations", "",
        *_switch_table(records, TABLE_II, ["verify STOP", "memory model", "probability map"],
                       settings, boot), "",
        "## Table IV — probability-map terms (o_f footprint, o_d distance, o_s semantics)", "",
        *_switch_table(records, TABLE_IV, ["o_f", "o_d", "o_s"], settings, boot), "",
        "## Every method", "",
        "| method | setting | episodes | SR (%) | SPL (%) | mean steps | memory used | "
        + " | ".join(FAILURE_CAUSES) + " |",
        "|" + "---|" * (7 + len(FAILURE_CAUSES)),
    ]
    for setting in settings:
        for m in methods:
            sel = _select(records, m, setting)
            if not sel:
                continue
            summary = summarise(sel, boot)
            fails = failure_counts(sel)
            steps = sum(r.steps for r in sel) / len(sel)
            used = sum(r.memory_used for r in sel)
            out.append(f"| {m} | {setting} | {len(sel)} | {_pct(summary.sr)} | "
                       f"{_pct(summary.spl)} | {steps:.0f} | {used} | "
                       + " | ".join(str(fails[c]) for c in FAILURE_CAUSES) + " |")
    out += ["", "Failure causes: `wrong_stop` STOP farther than 1 m from every goal instance; "
            "`never_saw_goal` no frame showed ≥ min_pixels of a goal instance (simulator "
            "segmentation); `saw_not_reached` seen but the robot never stood within 1 m; "
            "`timeout` stood within 1 m at some step but the budget ran out before a STOP.",
            "", "## Fig. 5 — SR and SPL by goal index within a lifelong group", ""]
    if figure:
        out += [f"![SR and SPL vs goal index]({figure})", ""]
    curves = {m: by_goal_index(_select(records, m, LIFELONG)) for m in methods}
    indices = sorted({k for c in curves.values() for k in c})
    if indices:
        out += ["| method | " + " | ".join(f"goal {_goal_bin(k)} SR / SPL" for k in indices)
                + " |",
                "|" + "---|" * (1 + len(indices))]
        for m, curve in curves.items():
            cells = [f"{100 * curve[k][0]:.0f} / {100 * curve[k][1]:.0f} (n={curve[k][2]})"
                     if k in curve else "–" for k in indices]
            out.append(f"| {m} | " + " | ".join(cells) + " |")
        out.append("")
    out += _category_table(records, methods, settings)
    out += ["## Decision-loop time per step (ms)", "",
            "| method | setting | " + " | ".join(TIMED_MODULES) + " | total |",
            "|" + "---|" * (3 + len(TIMED_MODULES))]
    for setting in settings:
        for m in methods:
            sel = _select(records, m, setting)
            if sel:
                t = time_per_step(sel)
                out.append(f"| {m} | {setting} | "
                           + " | ".join(f"{1000 * t[k]:.1f}" for k in TIMED_MODULES)
                           + f" | {1000 * sum(t.values()):.1f} |")
    out += ["", "`agent` is the episode's wall time minus the other modules: Algorithm 1's "
            "decisions incl. frontier extraction, planning and memory queries.", "",
            "## The paper's orderings on these numbers", "",
            "Judged on paired differences (the same episodes, seeds and starts for both "
            "methods): *holds* only where the paired 95 % bootstrap interval of Δ SR lies "
            "above 0, *reversed* where it lies below, *not resolved* where it holds 0.", "",
            *_expectations(records, boot), "",
            "## Paired differences against oval", "",
            *_paired_table(records, methods, settings, boot), "",
            "## Memory quality (lifelong, evaluator)", "",
            "Each episode's memory at its end, entries matched to the simulator's instances "
            "within 0.3 m (oval_ros/benchmark/memory_quality.py), averaged over episodes; "
            "a seen object covered >= 0.26 % of a frame (200 px at 320x240); purity counts "
            "synonyms; wrong candidates: goal-query answers that were no instance of the "
            "goal's category, over all answers.", "",
            *_memory_table(records, methods), "",
            "## Methods", "", "| method | what changes | overrides |", "|---|---|---|"]
    for m in methods:
        spec = METHODS[m]
        out.append(f"| {m} | {spec.description} | "
                   f"`{json.dumps(describe_overrides(spec.overrides))}` |")
    out.append("")
    for m in info.failure_pictures:
        out += _failure_table(records, m)
    return "\n".join(out) + "\n"


def draw_goal_index_figure(records: Sequence[EpisodeRecord], path: Path,
                           size: tuple[int, int] = (900, 380)) -> bool:
    """Fig. 5 as a PNG: SR (left) and SPL (right) in % vs goal index, one line per method
    (lifelong records only); False (no file) when there is nothing to draw."""
    methods, _ = _present(records)
    curves = {m: by_goal_index(_select(records, m, LIFELONG)) for m in methods}
    curves = {m: c for m, c in curves.items() if c}
    if not curves:
        return False
    last = max(max(c) for c in curves.values())
    colours = series_colours(len(curves))
    width, height = size
    img = Image.new("RGB", size, "white")
    draw = ImageDraw.Draw(img)
    legend_w, gap = 130, 50
    panel_w = (width - 50 - gap - legend_w) // 2
    for panel, title in enumerate(("SR (%)", "SPL (%)")):
        x0, y0 = 50 + panel * (panel_w + gap), 30
        x1, y1 = x0 + panel_w, height - 45
        draw.rectangle((x0, y0, x1, y1), outline="black")
        draw.text((x0 + panel_w // 2 - 20, 10), title, fill="black")
        for v in range(0, 101, 25):
            y = y1 - (y1 - y0) * v / 100
            draw.line((x0 - 4, y, x0, y), fill="black")
            draw.text((x0 - 28, y - 6), f"{v}", fill="black")
        for k in range(last + 1):
            x = x0 + (x1 - x0) * (k / last if last else 0.5)
            draw.line((x, y1, x, y1 + 4), fill="black")
            draw.text((x - 3, y1 + 8), _goal_bin(k), fill="black")
        draw.text((x0 + panel_w // 2 - 30, height - 20), "goal index", fill="black")
        for colour, curve in zip(colours, curves.values(), strict=True):
            pts = [(x0 + (x1 - x0) * (k / last if last else 0.5),
                    y1 - (y1 - y0) * curve[k][panel]) for k in sorted(curve)]
            if len(pts) > 1:
                draw.line(pts, fill=colour, width=2)
            for x, y in pts:
                draw.ellipse((x - 3, y - 3, x + 3, y + 3), fill=colour)
    for n, (m, colour) in enumerate(zip(curves, colours, strict=True)):
        y = 35 + 16 * n
        lx = width - legend_w + 10
        draw.line((lx, y + 6, lx + 15, y + 6), fill=colour, width=3)
        draw.text((lx + 20, y), m, fill="black")
    img.save(path)
    return True


def write_outputs(records: Sequence[EpisodeRecord], info: RunInfo, out_dir: Path) -> Path:
    """report.md, episodes.csv, episodes.json and fig5_goal_index.png in ``out_dir``;
    returns the report's path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / "episodes.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=csv_columns())
        writer.writeheader()
        for r in records:
            writer.writerow(r.csv_row())
    payload: dict[str, Any] = {
        "format": "oval_benchmark_episodes", "run": asdict(info),
        "methods": {m: describe_overrides(METHODS[m].overrides) for m in METHODS},
        "episodes": [r.to_dict() for r in records],
    }
    (out_dir / "episodes.json").write_text(json.dumps(payload, indent=1) + "\n",
                                           encoding="utf-8")
    figure = "fig5_goal_index.png"
    drawn = draw_goal_index_figure(records, out_dir / figure)
    report = out_dir / "report.md"
    report.write_text(render_markdown(records, info, figure if drawn else None),
                      encoding="utf-8")
    return report


def load_records(path: Path) -> list[EpisodeRecord]:
    """The episode records of an episodes.json written by :func:`write_outputs`."""
    data = json.loads(path.read_text(encoding="utf-8"))
    if data.get("format") != "oval_benchmark_episodes":
        raise ValueError(f"{path} is not an oval_benchmark episodes file")
    return [EpisodeRecord.from_dict(d) for d in data["episodes"]]
