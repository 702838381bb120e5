"""Hierarchies as data: the paper's presets and validated live edits."""

import pytest

from dcm_stepping.controllers.hid.hierarchy import PRESETS, Hierarchy, TaskEntry, get_preset


def test_presets_are_the_papers():
    dcm_first = get_preset("dcm-first")
    assert dcm_first.rank_of("com") == 1 and dcm_first.rank_of("swing_foot") == 1
    assert dcm_first.rank_of("posture") == 2
    assert dcm_first.rank_of("base_orientation") == 1  # weighted, see PRESETS
    assert dcm_first.weight_of("base_orientation") < dcm_first.weight_of("com")
    posture_first = get_preset("posture-first")
    assert posture_first.rank_of("com") is None
    assert posture_first.rank_of("swing_foot") == 1
    # the upper body's posture at rank 1, the joint posture below it (see PRESETS)
    assert posture_first.rank_of("base_orientation") == 1 and posture_first.rank_of("posture") == 2


def test_edits_return_new_validated_hierarchies():
    h = get_preset("dcm-first")
    moved = h.with_task_at("posture", 1)
    assert moved.rank_of("posture") == 1 and h.rank_of("posture") == 2
    assert len(moved.ranks) == 1  # rank 2 held only posture: it is gone
    off = h.without("com")
    assert off.rank_of("com") is None and off.rank_of("swing_foot") == 1
    weighted = h.with_weight("com", 5.0)
    assert weighted.weight_of("com") == 5.0 and h.weight_of("com") == 1.0
    # ranks count in the hierarchy before the edit; a level it empties is removed
    only = Hierarchy("x", ((TaskEntry("com"),), (TaskEntry("posture"),)))
    assert only.with_task_at("com", 2).ranks == ((TaskEntry("posture"), TaskEntry("com")),)
    on_top = get_preset("posture-first").with_task_on_top("com")
    assert on_top.ranks[0] == (TaskEntry("com"),) and on_top.rank_of("swing_foot") == 2
    assert on_top.rank_of("posture") == 3
    appended = h.with_task_at("com", 3)
    assert appended.rank_of("com") == 3 and appended.rank_of("swing_foot") == 1


def test_bad_edits_are_clear_errors():
    h = get_preset("dcm-first")
    with pytest.raises(ValueError, match="valid tasks"):
        h.with_task_at("arms", 1)
    with pytest.raises(ValueError, match="rank must be in"):
        h.with_task_at("com", 7)
    with pytest.raises(ValueError, match="empty"):
        Hierarchy("x", ((TaskEntry("com"),), ()))
    with pytest.raises(ValueError, match="twice"):
        Hierarchy("x", ((TaskEntry("com"), TaskEntry("com")),))
    with pytest.raises(ValueError, match="weight"):
        TaskEntry("com", -1.0)
    with pytest.raises(ValueError, match="presets"):
        get_preset("upside-down")
    with pytest.raises(ValueError, match="switched off"):
        get_preset("posture-first").with_weight("com", 2.0)
    assert set(PRESETS) == {"dcm-first", "posture-first", "point-feet"}
