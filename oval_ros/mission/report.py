"""The mission's report folder: summary JSON, memory JSON, a picture per goal, the log."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from oval_ros.mission.client import GoalRecord
from oval_ros.mission.picture import goal_picture
from sim_bridge.world import World


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_") or "goal"


def write_report(out: Path, world: World, floor: int, records: list[GoalRecord],
                 log_lines: list[str], options: dict[str, Any]) -> None:
    """Write everything a user needs to see what happened."""
    out.mkdir(parents=True, exist_ok=True)
    summary = []
    for r in records:
        title = (f"goal {r.index + 1}: {r.goal!r} - {r.outcome}, success "
                 f"{'yes' if r.success else 'no'}, {r.steps} steps, SPL {r.spl:.3f}")
        entries = [(e["position"][0], e["position"][1], e["label"]) for e in r.entries]
        picture = goal_picture(world, floor, title, r.occupancy, r.trajectory, r.frontiers,
                               entries, r.target)
        name = f"goal_{r.index + 1}_{_slug(r.goal)}.png"
        picture.save(out / name)
        summary.append({
            "goal": r.goal, "category": r.category, "goal_id": r.goal_id,
            "outcome": r.outcome, "message": r.message, "success": r.success,
            "steps": r.steps, "path_length": r.travelled,
            "shortest_path": r.shortest if math.isfinite(r.shortest) else None,
            "spl": r.spl, "memory_used": r.memory_used,
            "candidates_tried": r.candidates_tried, "frontiers_tried": r.frontiers_tried,
            "seconds": r.seconds, "picture": name, "memory_quality": r.memory_quality,
        })
    (out / "summary.json").write_text(json.dumps(
        {"world": world.name, "floor": floor, "options": options, "goals": summary},
        indent=1) + "\n")
    last = records[-1].entries if records else []
    (out / "memory.json").write_text(json.dumps(last, indent=1) + "\n")
    (out / "mission.log").write_text("\n".join(log_lines) + "\n")
