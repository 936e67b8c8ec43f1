"""A cheap, deterministic stand-in for `studies.sweep_compute.compute_task` in the runner and
CLI tests (a light module: worker processes import it quickly)."""
import time
from pathlib import Path

from studies.runner import PointStore, Task, point_key

PHANTOMS = ("female-26-bmi22", "male-37-bmi29")


def fake_result(point: dict) -> dict:
    """A line in the value per phantom (R, X in ohm) and a mesh-size stand-in."""
    base = 100.0 + 7.0 * PHANTOMS.index(point["phantom"])
    return {"R_ohm": base - 30.0 * point["value"], "X_ohm": -0.4 * base - 5.0 * point["value"],
            "dofs": 1000 + PHANTOMS.index(point["phantom"])}


def fake_compute(task: Task, store_root: str) -> None:
    """Compute and store each point as soon as it is done (like sweeps' compute_task); one
    line per stored point in ``store_root/computed.log``."""
    store = PointStore(store_root)
    log = Path(store_root) / "computed.log"
    for p in task.points:
        if p.get("fail"):
            raise RuntimeError(f"point {p['value']} refuses")
        time.sleep(p.get("sleep", 0.0))
        store.put(p, fake_result(p))
        with open(log, "a") as handle:
            handle.write(point_key(p) + "\n")


def make_tasks(values=(0.3, 0.5, 0.7, 0.9, 1.1), sleep=0.0, phantoms=PHANTOMS, split=1):
    """Per phantom a nominal point and the sweep points, in ``split`` tasks."""
    tasks = []
    for ph in phantoms:
        pts = [{"phantom": ph, "sweep": "blood-conductivity", "value": 0.7, "nominal": True,
                "sleep": sleep}]
        pts += [{"phantom": ph, "sweep": "blood-conductivity", "value": v, "nominal": False,
                 "sleep": sleep} for v in values]
        for i in range(split):
            tasks.append(Task(f"{ph}/{i}", tuple(pts[i::split])))
    return tasks


def forgetful_compute(task: Task, store_root: str) -> None:
    """Returns without storing anything (the runner must count the points as failed)."""


def failing_compute(task: Task, store_root: str) -> None:
    raise RuntimeError("solver diverged")
