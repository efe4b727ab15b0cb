"""The Ray executor runs the same tasks as the serial runner and gives the same records.

A private local Ray instance (2 CPUs) is started by the test; the test is skipped, with the
reason, only where Ray is not installed or cannot start on this machine.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from oval_ros.benchmark.dataset import build_dataset
from oval_ros.benchmark.episode import LIFELONG, RunSettings
from oval_ros.benchmark.pictures import PictureRequest
from oval_ros.benchmark.runner import (
    execute,
    execute_ray,
    make_tasks,
    ray_runtime_env,
    run_benchmark,
)

TINY = RunSettings(seed=5, width=160, height=120, max_steps=30)


def test_ray_matches_the_serial_run(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray", reason="ray is not installed (requirements.txt has it)")
    dataset = build_dataset(seed=3, worlds=1, episodes_per_group=2)
    pictures = tmp_path / "pictures"
    pictures.mkdir()
    tasks = make_tasks(dataset, ["oval", "no-memory"], [LIFELONG], TINY,
                       PictureRequest(str(pictures), ("oval", "no-memory")))
    serial_dir = tmp_path / "serial"
    serial_dir.mkdir()
    serial_tasks = make_tasks(dataset, ["oval", "no-memory"], [LIFELONG], TINY,
                              PictureRequest(str(serial_dir), ("oval", "no-memory")))
    serial = execute(serial_tasks, workers=1)
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 runtime_env=ray_runtime_env(), _node_ip_address="127.0.0.1")
    except Exception as err:
        pytest.skip(f"a local Ray instance cannot start here: {err}")
    try:
        distributed = execute_ray(tasks, workers=2)
    finally:
        ray.shutdown()
    assert [r.outcome() for r in distributed] == [r.outcome() for r in serial]
    assert len(distributed) == sum(t.episodes for t in tasks) >= 2
    # Pictures travel back as bytes: the same files, written by this process.
    names = sorted(p.name for p in serial_dir.glob("*.png"))
    assert sorted(p.name for p in pictures.glob("*.png")) == names
    for name in names:
        assert (pictures / name).read_bytes() == (serial_dir / name).read_bytes()


def test_unknown_executor_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown executor"):
        run_benchmark([], 1, executor="dask")
