"""task=optimize's stages outside a Hydra app: composed from the package's conf, overrides
applied, bad stages refused. Inside the CLI (config dirs,
multirun): tests/system/test_optimize_stages.py."""

from __future__ import annotations

import pytest

from cbh_exu.app.runners import optimize_stages as parse_stages
from cbh_exu.app.task_files import compose_task, load_task
from cbh_exu.studies.task_spec import TaskError


def test_outside_a_hydra_app_stages_compose_from_the_package_conf():
    (freq,), _, _ = parse_stages({"stages": [{"task": "frequency",
                                               "overrides": ["task.n_points=5"]}]})
    assert freq.task.name == "frequency" and freq.task.n_points == 5
    assert load_task("frequency").n_points == 11  # the file itself is unchanged
    assert compose_task("size")["couplings"] == {"design.depth": 1, "design.height": 1,
                                                 "design.thickness": 1}
    with pytest.raises(TaskError, match="unknown task 'nope'.*frequency"):
        load_task("nope")
    with pytest.raises(TaskError, match="overrides are a list"):
        parse_stages({"stages": [{"task": "frequency", "overrides": "task.n_points=5"}]})
    with pytest.raises(TaskError, match="by name"):
        parse_stages({"stages": [{"task": {"name": "x", "couplings": {"design.width": 1}},
                                  "overrides": ["task.n_points=5"]}]})
