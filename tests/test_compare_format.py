"""compare's tables: a pose task's task error in m and rad apart, planar tables unchanged."""

from robotfb.analysis import compare_format as cf


def _summary(name, pose):
    s = {"observer": name, "seeds": 1, "diverged": [], "error": None, "tail_window": 2.5}
    for k in cf.KEYS:
        s[k], s[k + "_std"] = 1e-3, 0.0
    if pose:
        for k in cf.POSE_KEYS:
            s[k], s[k + "_std"] = 2e-4, 0.0
    return s


def test_pose_tables_split_the_task_error_by_unit():
    pose = [_summary("model-free", True)]
    text = cf.table(pose, "caption", 1)
    head, units = text.splitlines()[:2]
    assert "final |e|p" in head and "final |e|R" in head and "RMS |e|" not in head
    assert "rad" in units.split() and units.split()[0] == "m"
    md = cf.markdown(pose, "caption", 1)
    assert "final \\|e\\| orientation [rad]" in md and "[m and rad]" not in md
    assert "final_abs_e_orientation" in cf.to_csv(pose).splitlines()[0]


def test_planar_tables_keep_their_columns():
    planar = [_summary("model-free", False)]
    assert cf.table_cols(planar) == cf.TABLE_COLS and cf.all_cols(planar) == cf.ALL_COLS
    assert "RMS |e|" in cf.table(planar, "caption", 1).splitlines()[0]
