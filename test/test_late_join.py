"""Late detections join the frame they were computed on, within bounds (no ROS)."""

from __future__ import annotations

from oval_ros.memory.late_join import DETECTIONS, FRAME, DetectionJoiner

MS = 1_000_000
T0 = 1000 * MS
PERIOD = 33 * MS  # a 30 Hz camera


def joiner(**kwargs: float) -> tuple[DetectionJoiner, list[str]]:
    why: list[str] = []
    args = {"slop": 0.01, "max_delay": 3.0, "max_frames": 200} | kwargs
    return DetectionJoiner(args["slop"], args["max_delay"], int(args["max_frames"]),
                           on_discard=why.append), why


def test_detections_two_seconds_late_join_their_frame_not_the_newest() -> None:
    j, why = joiner()
    joined = []
    for k in range(100):  # 3.3 s of frames; detections of frame k come 2 s (60 frames) late
        joined += j.add(FRAME, T0 + k * PERIOD, f"frame{k}")
        if k >= 60 and k % 10 == 0:
            joined += j.add(DETECTIONS, T0 + (k - 60) * PERIOD, f"det{k - 60}")
    assert [(s[DETECTIONS], s[FRAME]) for s in joined] == [
        (f"det{k}", f"frame{k}") for k in range(0, 40, 10)]
    assert not why


def test_detections_stamped_near_a_frame_join_the_nearest_one() -> None:
    j, _ = joiner(slop=0.02)
    for k in range(5):
        j.add(FRAME, T0 + k * 100 * MS, k)
    assert j.add(DETECTIONS, T0 + 212 * MS, "d") == [{DETECTIONS: "d", FRAME: 2}]
    assert j.add(DETECTIONS, T0 + 350 * MS, "between") == []  # 50 ms from both: no frame
    assert j.discarded == 1


def test_detections_before_their_frame_wait_for_it() -> None:
    j, why = joiner()
    assert j.add(DETECTIONS, T0, "fast") == []
    assert j.add(FRAME, T0, "frame") == [{DETECTIONS: "fast", FRAME: "frame"}]
    assert j.add(DETECTIONS, T0 + PERIOD, "fast2") == []
    assert j.add(FRAME, T0 + 2 * PERIOD, "skipped") == []  # its frame never came
    assert j.discarded == 1 and "no item within the slop" in why[0]


def test_detections_later_than_the_delay_or_the_buffer_are_discarded() -> None:
    j, _ = joiner(max_delay=1.0, max_frames=1000)
    for k in range(100):
        j.add(FRAME, T0 + k * PERIOD, k)
    assert j.add(DETECTIONS, T0 + 10 * PERIOD, "3 s late") == [] and j.discarded == 1
    assert j.add(DETECTIONS, T0 + 80 * PERIOD, "0.6 s late") == [{DETECTIONS: "0.6 s late",
                                                                  FRAME: 80}]
    j, _ = joiner(max_frames=20)
    for k in range(100):
        j.add(FRAME, T0 + k * PERIOD, k)
        assert len(j._items[FRAME]) <= 20
    assert j.add(DETECTIONS, T0 + 70 * PERIOD, "gone") == [] and j.discarded == 1
    assert j.add(DETECTIONS, T0 + 90 * PERIOD, "kept") == [{DETECTIONS: "kept", FRAME: 90}]


def test_waiting_detections_are_bounded() -> None:
    j, why = joiner()
    for k in range(20):  # a labeller far ahead of frames that never come
        j.add(DETECTIONS, T0 + k * PERIOD, k)
        assert len(j._pivots) <= 8
    assert j.discarded == 12 and "the window is full" in why[0]


def test_reset_forgets_frames_and_waiting_detections() -> None:
    j, _ = joiner()
    j.add(FRAME, T0, "frame")
    j.add(DETECTIONS, T0 + 5 * PERIOD, "waiting")
    j.reset()
    assert j.add(DETECTIONS, T0, "d") == []  # "frame" was forgotten
    assert j.add(FRAME, T0, "again") == [{DETECTIONS: "d", FRAME: "again"}]
    assert j.add(FRAME, T0 + 5 * PERIOD, "f") == []  # and so was "waiting"
