"""Labels with units: from the table, from the configuration schema, mixed units named."""

from robotfb.view.labels import is_pose, label, unit


def test_table_and_schema_labels():
    assert label("simulation.dt") == "sample period dt [s]"
    assert label("rms_abs_e_tail") == "RMS |e|, tail window [m]"
    assert label("max_abs_e_orientation") == "max |e| orientation [rad]"
    # not in the table: from the schema's description "..., unit"
    assert label("stop.max_condition").startswith("stop when cond(J)")
    assert label("simulation.record_every") == "keep every k-th sample in the time series"
    assert label("no.such.key") == "no.such.key"


def test_pose_tasks_never_label_the_mixed_norm_in_m():
    assert label("max_abs_e", pose=True) == "max |e| (m and rad mixed)"
    assert unit("max_abs_e", pose=True) == "m and rad" and unit("max_abs_e") == "m"
    assert is_pose({"robot parameters": {"task": "pose (x, y, z, rx, ry, rz)"}})
    assert not is_pose({"robot parameters": {"task": "position (x, y, z)"}})
