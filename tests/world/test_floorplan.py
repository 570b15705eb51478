import numpy as np
import pytest

from activeview.world.catalog import CATEGORIES, CATEGORY_TARGETS, OBJECT_CLASSES
from activeview.world.config import WorldConfig
from activeview.world.floorplan import generate_floorplan, plan_ids

CONFIG = WorldConfig()


@pytest.mark.parametrize("category", CATEGORIES)
def test_plans_are_deterministic_and_differ_between_indices(category):
    a = generate_floorplan(CONFIG, category, "train", 3)
    b = generate_floorplan(CONFIG, category, "train", 3)
    c = generate_floorplan(CONFIG, category, "train", 4)
    assert a == b
    assert a.primitives != c.primitives


@pytest.mark.parametrize("category", CATEGORIES)
def test_targets_are_category_typical_and_come_first(category):
    for index in range(4):
        plan = generate_floorplan(CONFIG, category, "test", index)
        kinds = [obj.kind for obj in plan.targets]
        assert kinds and set(kinds) <= set(CATEGORY_TARGETS[category])
        assert [obj.instance for obj in plan.targets] == list(range(1, len(kinds) + 1))
        assert all(obj.label == OBJECT_CLASSES.index(obj.kind) for obj in plan.targets)
        assert all(obj.label == -1 for obj in plan.objects[len(kinds) :])


def test_objects_stay_inside_the_room_and_floor_objects_do_not_overlap():
    for category in CATEGORIES:
        plan = generate_floorplan(CONFIG, category, "val", 0)
        width, depth = plan.size
        floor = [obj for obj in plan.objects if obj.blocks]
        for obj in plan.objects:
            assert obj.lo[0] >= -1e-6 and obj.lo[1] >= -1e-6
            assert obj.hi[0] <= width + 1e-6 and obj.hi[1] <= depth + 1e-6
        for i, a in enumerate(floor):
            for b in floor[i + 1 :]:
                overlap = np.minimum(a.hi[:2], b.hi[:2]) - np.maximum(a.lo[:2], b.lo[:2])
                assert (overlap <= 1e-6).any(), (plan.name, a.kind, b.kind)


def test_world_covers_every_class_and_plan_ids_follow_the_splits():
    seen = {
        obj.kind
        for c in CATEGORIES
        for i in range(3)
        for obj in generate_floorplan(CONFIG, c, "train", i).targets
    }
    assert len(seen) >= 12
    ids = plan_ids(CONFIG)
    assert len(ids) == 4 * 30 and len(plan_ids(CONFIG, "test")) == 4 * 5
