"""Process level (issue 27): a lifelong run of the mission's graph with the memory and the
mapping SIGKILLed and restarted mid-goal (oval_testing.chaos; benchmarks/chaos.py is the
long version). The goals must still complete: a restarted node is healed by the graph, so
a kill is no reason for a goal to fail. The other nodes keep their processes, the memory's
database holds every entry published before its kill, the map is rebuilt.
"""

from __future__ import annotations

import os
from pathlib import Path

from oval_testing.chaos import Kill, run_chaos

GOALS = ["cup", "remote control", "sofa"]
# Moments by event: the memory at goal 1's 10th status (it has entries by then), the
# mapping at goal 2's 3rd.
PLAN = [Kill("memory", 0, 10), Kill("mapping", 1, 3)]


def test_goals_complete_through_kills_and_restarts(tmp_path: Path) -> None:
    lines: list[str] = []
    result = run_chaos(tmp_path, GOALS, 0, PLAN, int(os.environ["ROS_DOMAIN_ID"]),
                       say=lines.append)
    report = "\n".join(lines)
    assert not result.problems(len(GOALS)), (result.problems(len(GOALS)), report)
    assert [k.kill for k in result.kills] == PLAN, report
    memory, mapping = result.kills
    assert memory.at_status == 10 and memory.published > 0, report
    assert mapping.rebuilt_cells > 0, report
    assert all(r.outcome for r in result.records), report
