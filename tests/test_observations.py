"""The observation sets: the seed's nine, and the extended ones checked on known states."""

import mujoco
import numpy as np
import pytest

from tombo import observations


def _state(yaw=0.0, pos=(0.0, 0.0, 10.0), vel=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0)):
    qpos = np.zeros((1, 15))
    qvel = np.zeros((1, 14))
    qpos[0, :3] = pos
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 0.0, 1.0]), yaw)
    qpos[0, 3:7] = quat
    qvel[0, :3] = vel
    qvel[0, 3:6] = rates
    return qpos, qvel


DOFS = np.array([6, 8, 10, 12])


def test_sizes_and_names():
    assert observations.SETS == {"seed": 9, "velocity": 16, "station": 18}
    assert len(observations.NAMES) == 18
    with pytest.raises(ValueError, match="seed, velocity, station"):
        observations.size("everything")


def test_velocity_set_is_in_the_heading_frame():
    # heading 90 degrees (nose along world +y), flying along world +y at 2 m/s, climbing 0.5
    qpos, qvel = _state(yaw=np.pi / 2, pos=(0.0, 0.0, 10.7), vel=(0.0, 2.0, 0.5),
                        rates=(0.1, -0.2, 3.0))
    obs = observations.observe("velocity", qpos, qvel, DOFS, target=(0.0, 0.0, 10.0))[0]
    seed = observations.observe("seed", qpos, qvel, DOFS)[0]
    np.testing.assert_array_equal(obs[:9], seed)  # the seed's nine come first, unchanged
    np.testing.assert_allclose(obs[9:], [0.7, 0.5, 2.0, 0.0, 0.01, -0.02, 0.3], atol=1e-12)


def test_station_points_to_the_target_from_the_body():
    # nose along world +y; target 1 m ahead of the nose and 3 m to its right (clipped to 2)
    qpos, qvel = _state(yaw=np.pi / 2, pos=(1.0, 1.0, 10.0))
    obs = observations.observe("station", qpos, qvel, DOFS, target=(4.0, 2.0, 10.0))[0]
    np.testing.assert_allclose(obs[16:], [1.0, -2.0], atol=1e-12)
    # the same geometry turned by any yaw reads the same (heading frame)
    turn = 0.7
    c, s = np.cos(turn), np.sin(turn)
    rot = np.array([[c, -s], [s, c]])
    qpos2, qvel2 = _state(yaw=np.pi / 2 + turn, pos=(*(rot @ [1.0, 1.0]), 10.0))
    obs2 = observations.observe("station", qpos2, qvel2, DOFS,
                                target=(*(rot @ [4.0, 2.0]), 10.0))[0]
    np.testing.assert_allclose(obs2[16:], obs[16:], atol=1e-12)
