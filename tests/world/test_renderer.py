import numpy as np
import pytest

from activeview.world.annotate import annotate
from activeview.world.config import WorldConfig
from activeview.world.floorplan import generate_floorplan
from activeview.world.grid import build_pose_graph
from activeview.world.renderer import Renderer

CONFIG = WorldConfig()


@pytest.fixture(scope="module")
def scene():
    plan = generate_floorplan(CONFIG, "living_room", "train", 1)
    graph = build_pose_graph(plan, CONFIG.grid)
    poses = np.random.default_rng(0).choice(graph.n_poses, 48, replace=False)
    with Renderer(CONFIG.camera) as renderer:
        renderer.load(plan)
        views = renderer.render(graph.pose_xy[poses], graph.pose_yaw[poses])
        again = renderer.render(graph.pose_xy[poses[:8]], graph.pose_yaw[poses[:8]])
    return plan, views, again


def test_views_have_the_configured_shapes_and_ranges(scene):
    plan, views, _ = scene
    res = CONFIG.camera.resolution
    assert views.rgb.shape == (48, res, res, 3) and views.rgb.dtype == np.uint8
    assert views.depth.shape == (48, res, res) and views.depth.dtype == np.float32
    assert views.depth.min() > 0 and views.depth.max() <= CONFIG.camera.max_depth
    assert views.instance.max() <= len(plan.objects)
    assert views.rgb.std() > 10  # textured, lit scenes, not flat colour


def test_rendering_is_deterministic(scene):
    _, views, again = scene
    np.testing.assert_array_equal(views.rgb[:8], again.rgb)
    np.testing.assert_array_equal(views.depth[:8], again.depth)
    np.testing.assert_array_equal(views.instance[:8], again.instance)


def test_ground_truth_boxes_enclose_exactly_the_instance_masks(scene):
    plan, views, _ = scene
    truth = annotate(views.instance, views.unoccluded)
    res = CONFIG.camera.resolution
    checked = 0
    for i in range(len(views.rgb)):
        for slot in range(len(plan.targets)):
            ys, xs = np.nonzero(views.instance[i] == slot + 1)
            assert truth.visible_pixels[i, slot] == len(xs)
            if len(xs) == 0:
                assert not truth.gt_box[i, slot].any()
                continue
            expected = np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]) / res
            np.testing.assert_allclose(truth.gt_box[i, slot], expected, atol=1e-6)
            checked += 1
    assert checked > 10


def test_visible_fraction_is_at_most_one_and_the_silhouette_bounds_the_visible_pixels(scene):
    _, views, _ = scene
    truth = annotate(views.instance, views.unoccluded)
    assert (truth.visible_pixels <= views.unoccluded).all()
    assert (truth.visible_fraction >= 0).all() and (truth.visible_fraction <= 1).all()
    assert ((truth.visible_fraction > 0) & (truth.visible_fraction < 0.99)).any()  # occlusion


def test_render_before_load_is_an_error():
    with Renderer(CONFIG.camera) as renderer, pytest.raises(RuntimeError, match="before"):
        renderer.render(np.zeros((1, 2)), np.zeros(1))
