"""Report, outputs, progress bar and command line of the benchmark."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from pathlib import Path

import pytest
from PIL import Image

from oval_ros.benchmark.cli import PRESETS, build_parser, main, select_tasks
from oval_ros.benchmark.episode import RunSettings
from oval_ros.benchmark.pictures import picture_name
from oval_ros.benchmark.progress import Progress, format_bar, format_duration
from oval_ros.benchmark.records import EpisodeRecord, csv_columns
from oval_ros.benchmark.report import RunInfo, load_records, render_markdown, write_outputs
from sim_bridge.episodes import Dataset, Episode, Group, WorldRef


def rec(method: str, setting: str, idx: int, success: bool, spl: float,
        failure: str = "") -> EpisodeRecord:
    return EpisodeRecord(
        method=method, setting=setting, episode_id=f"w_{idx:04d}", scene="w", group_index=0,
        goal_index=idx, goal="cup", starts_fresh=idx == 0, floor=0, start_x=0.5,
        start_y=0.5, start_yaw=0.0, end_x=1.0, end_y=2.0, success=success, stopped=success,
        spl=spl, shortest=float("inf") if idx == 9 else 2.0, path_length=3.0, steps=40,
        end_reason="verified" if success else "step_budget", failure=failure,
        goal_seen=True, first_seen_step=3, reached_goal_region=success, memory_used=idx > 0,
        candidates_tried=0, frontiers_tried=1,
        timing={"render": 0.4, "labeller": 0.1, "agent": 0.3},
    )


RECORDS = [rec("oval", "lifelong", 0, False, 0.0, "timeout"),
           rec("oval", "lifelong", 1, True, 0.5),
           rec("vlfm-like", "lifelong", 0, False, 0.0, "never_saw_goal"),
           rec("vlfm-like", "lifelong", 1, False, 0.0, "wrong_stop"),
           rec("oval", "standard", 9, False, 0.0, "saw_not_reached")]
INFO = RunInfo("oval_benchmark --preset quick", "test machine", 90.0, 2, RunSettings(), 1, 1, 2)


def test_markdown_tables_hold_the_numbers() -> None:
    md = render_markdown(RECORDS, INFO, "fig.png")
    assert "`oval_benchmark --preset quick`" in md and "test machine" in md
    # Table I row of oval: lifelong SR 50 %, SPL 25 %; standard SR 0.
    row = next(line for line in md.splitlines() if line.startswith("| oval | ✓ | ✓ | 50.0"))
    assert "25.0 [" in row and "| 0.0 [0.0, 0.0] |" in row
    assert "| vlfm-like | ✓ | × | 0.0 [0.0, 0.0] | 0.0 [0.0, 0.0] | not run | not run |" in md
    assert "| oval | lifelong | 2 | 50.0" in md
    assert ("| vlfm-like | lifelong | 2 | 0.0 [0.0, 0.0] | 0.0 [0.0, 0.0] | 40 | 1 | "
            "1 | 0 | 1 | 0 |") in md
    assert "| oval | 0 / 0 (n=1) | 100 / 50 (n=1) |" in md
    # Paired on episodes w_0000, w_0001: oval wins one, vlfm-like none; 2 pairs cannot
    # resolve anything (the interval of +50 points reaches 0).
    row = next(line for line in md.splitlines() if line.startswith("| oval SR > vlfm-like"))
    assert row.startswith("| oval SR > vlfm-like SR | lifelong | 2 | +50.0 [+0.0, +100.0] | 1 |")
    assert row.endswith("| not resolved |")
    assert "| vlfm-like | lifelong | 2 | -50.0 [-100.0, +0.0] | 1 / 0 | 1 |" in md
    assert "![SR and SPL vs goal index](fig.png)" in md
    # 0.4 s render over 40 steps = 10 ms per step.
    assert "| oval | lifelong | 10.0 | 0.0 | 2.5 | 0.0 | 0.0 | 7.5 | 20.0 |" in md


def test_outputs_round_trip(tmp_path: Path) -> None:
    report = write_outputs(RECORDS, INFO, tmp_path)
    assert report.read_text(encoding="utf-8").startswith("# Lifelong ObjectNav benchmark")
    back = load_records(tmp_path / "episodes.json")
    assert [r.outcome() for r in back] == [r.outcome() for r in RECORDS]
    assert json.loads((tmp_path / "episodes.json").read_text())["episodes"][4]["shortest"] is None
    with open(tmp_path / "episodes.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == csv_columns() and len(rows) == 5
    assert rows[1]["spl"] == "0.5" and rows[1]["t_render"] == "0.4"
    img = Image.open(tmp_path / "fig5_goal_index.png")
    assert img.size == (900, 380)
    assert len(img.convert("RGB").getcolors(1 << 16) or []) > 3  # axes and curves drawn


def test_progress_bar_and_eta() -> None:
    assert format_duration(42) == "42s" and format_duration(185) == "3m05s"
    assert format_duration(3720) == "1h02m"
    bar = format_bar(10, 40, 60.0, width=8)
    assert bar == "[##......] 10/40  25%  elapsed 1m00s  ETA 3m00s"
    assert format_bar(0, 5, 1.0, width=4).endswith("ETA ?")
    out = io.StringIO()
    p = Progress(3, "x ", out)
    p.advance(2)
    p.close()
    assert out.getvalue().count("\r") == 2 and out.getvalue().endswith("\n")
    assert "2/3" in out.getvalue()


def test_cli_help_and_options(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "--episodes-per-group" in capsys.readouterr().out
    args = build_parser().parse_args(["--resolution", "160x120", "--goals", "cup, tv",
                                      "--methods", "oval,goat-like", "--setting", "both"])
    assert args.resolution == (160, 120) and args.goals == ["cup", "tv"]
    assert args.methods == ["oval", "goat-like"] and args.setting == "both"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--resolution", "big"])


def test_cli_tiny_run_writes_report(tmp_path: Path) -> None:
    out = tmp_path / "run"
    main(["--worlds", "1", "--episodes-per-group", "1", "--max-steps", "12", "--workers", "1",
          "--methods", "oval", "--setting", "standard", "--out", str(out), "--no-progress",
          "--seed", "2"])
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "--max-steps 12" in md and "step budget 12" in md
    records = load_records(out / "episodes.json")
    assert records and all(r.method == "oval" and r.setting == "standard" for r in records)
    assert all(r.steps <= 12 for r in records)
    # Failed oval episodes (12 steps cannot reach a goal) get a picture and a table row.
    assert "## Failed `oval` episodes" in md
    for r in records:
        assert (out / "failures" / picture_name(r)).is_file() == (not r.success)
        if not r.success:
            assert f"[png](failures/{picture_name(r)})" in md
    main(["--worlds", "1", "--episodes-per-group", "1", "--max-steps", "12", "--workers", "1",
          "--methods", "oval", "--setting", "standard", "--out", str(out), "--no-progress",
          "--seed", "2", "--failure-pictures", ""])
    assert not list((out / "failures").glob("*.png"))  # the old ones are gone, none drawn
    assert "## Failed" not in (out / "report.md").read_text(encoding="utf-8")


def test_failure_table_lists_target_and_verification_numbers() -> None:
    stopped = dataclasses.replace(rec("oval", "lifelong", 3, False, 0.0, "wrong_stop"),
                                  end_reason="verified", target_label="potted plant",
                                  stop_phi=0.61, stop_confidence=0.9)
    info = dataclasses.replace(INFO, failure_pictures=("oval",))
    md = render_markdown([*RECORDS, stopped], info, None)
    assert ("| lifelong | w_0003 | cup | wrong_stop | verified | potted plant | 0.61 | 0.90 | "
            "[png](failures/lifelong_oval_w_0003.png) |") in md
    assert "| lifelong | w_0000 | cup | timeout | step_budget | – | – | – |" in md
    assert "w_0001" not in md.split("## Failed `oval` episodes")[1]  # a success


def test_category_table_counts_successes() -> None:
    md = render_markdown(RECORDS, INFO, None)
    assert "## Successes by goal category (lifelong)" in md
    assert "| cup | 1/2 | 0/2 |" in md
    assert "![" not in md


def test_paper_preset_gives_each_method_its_share_of_the_groups() -> None:
    groups = tuple(Group(f"w{k}", 0.0, (Episode(f"w{k}_0", f"w{k}", 1, 0, 0.0,
                                               (1.0, 1.0, 0.0), 0.0, "cup", 2.0),))
                   for k in range(40))
    dataset = Dataset(0, "test", tuple(WorldRef(f"w{k}", k, "h") for k in range(40)), groups)
    preset = PRESETS["paper"]
    tasks = select_tasks(dataset, preset.methods, RunSettings(), None, preset.group_limits)
    counts: dict[tuple[str, str], int] = {}
    for t in tasks:
        counts[(t.setting, t.method)] = counts.get((t.setting, t.method), 0) + 1
    for m in ("oval", "vlfm-like", "no-memory", "no-verification", "no-sighting-gate"):
        assert counts[("lifelong", m)] == 30
    for m in ("goat-like", "paper-memory", "nearest-frontier", "no-distance", "no-semantic",
              "no-footprint"):
        assert counts[("lifelong", m)] == 15
    assert {m: n for (s, m), n in counts.items() if s == "standard"} == {
        "oval": 10, "vlfm-like": 10, "goat-like": 10}
    assert select_tasks(dataset, {"lifelong": ("goat-like",)}, RunSettings(), None, {}) != []
