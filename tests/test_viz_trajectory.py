"""Playing trajectories: real time, the scrub bar in seconds, velocities under the player or PNG."""

from __future__ import annotations

import numpy as np
import pytest

from planner import viz
from planner.errors import InvalidValue
from planner.trajectory import JointLimitEntry, JointLimitsSpec, time_parameterize
from planner.viz.plots import save_velocity_plot, velocity_svg
from planner.viz.results import timed_samples
from planner.world.world import World
from tests.test_viz import animation_clips, keys, page_commands


@pytest.fixture(scope="module")
def trajectory(panda):
    spec = JointLimitsSpec({n: JointLimitEntry(max_acceleration=10.0) for n in panda.joint_names})
    q0 = panda.space.neutral()
    path = np.array([q0, q0 + 0.4, q0 + np.r_[0.8, 0.4, 0.0, 0.2, 0.0, 0.3, 0.4]])
    return time_parameterize(panda, path, spec)


def test_page_plays_the_trajectory_in_real_time_with_a_velocity_panel(panda, trajectory):
    with viz.show(panda, World(), trajectory, print_url=False) as viewer:
        page = viewer.static_html()
        assert viewer.fps == 100 and viewer.duration == pytest.approx(trajectory.duration, abs=0.01)
        q_half = viewer.configuration_at(0.5 * trajectory.duration)
    expected = trajectory.sample(round(0.5 * trajectory.duration * 100) / 100).positions[0]
    np.testing.assert_allclose(q_half, expected, atol=1e-3)
    assert 'id="planner-velocities"' in page and "viewer.animator" in page
    clip = next(iter(animation_clips(page_commands(page)).values()))
    assert clip["fps"] == 100 and len(keys(clip, ".position")) == len(viewer.frames)


def test_velocity_plots(trajectory, tmp_path):
    samples = timed_samples(trajectory)
    svg = velocity_svg(samples)
    assert svg.count("<polyline") == 7 and 'id="planner-cursor"' in svg
    assert f"{trajectory.duration:.2f} s" in svg
    png = tmp_path / "v.png"
    save_velocity_plot(trajectory, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_trajectory_read_from_a_result_mapping(panda, trajectory):
    d = {"trajectory": trajectory.to_dict(0.02)}
    samples = timed_samples(d).in_order(panda)
    assert samples.duration == pytest.approx(trajectory.duration)
    np.testing.assert_allclose(samples.max_velocity, trajectory.limits.velocity)
    q = samples.positions_at(np.array([0.0, samples.duration]))
    np.testing.assert_allclose(q[-1], trajectory.path.waypoints[-1])
    assert timed_samples({"path": [[0.0] * 7]}) is None
    with pytest.raises(InvalidValue, match="result trajectory"):
        timed_samples({"trajectory": {"points": [{"time_from_start": 0}]}})
