"""``render_mode="rgb_array"``: a flight's current state through tombo's video renderer.

The scene is ``tombo.export.video``'s (its visual tuning, follow camera angles, yellow path and,
for a path task, the path followed in ``tombo fly``'s cyan;
MuJoCo's offscreen renderer on the backend ``tombo.export.gl`` picks), drawn from the
environment's own model at the flight's current pose; imported only when a frame is asked for.
"""

from __future__ import annotations

import copy

import numpy as np


def frames(env, ids) -> list[np.ndarray] | None:
    """The current frames of an environment's (single or vector) flights ``ids`` in
    ``render_mode="rgb_array"`` (else None); its renderer is made on the first call."""
    if env.render_mode != "rgb_array":
        return None
    if env._renderer is None:
        env._renderer = FrameRenderer(drawn_model(env.setup.model, env.setup.model_xml),
                                      *env.render_size, env.setup.config["model"]["scale"])
    f = env.flights
    dt = env.setup.control_dt
    return [env._renderer.frame(f.ev.qpos[i], f.path[i], float(f.k[i] * dt),
                                planned(f, i)) for i in ids]


PLAN_DT = 0.1  # the planned path's drawn samples [s]


def planned(flights, i: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Flight ``i``'s path (times, points), every ``PLAN_DT`` s of its samples; None where it
    follows none."""
    if flights.plan_position is None:
        return None
    dt = flights.setup.control_dt
    every = max(1, int(round(PLAN_DT / dt)))
    points = flights.plan_position[i, ::every]
    return np.arange(len(points)) * every * dt, points


def drawn_model(model, model_xml: str):
    """The model that draws the flight (its MJCF, with the dragonfly's looks), where it
    compiles and has the simulated model's bodies and coordinates; else the simulated one."""
    from tombo.trajectory import _drawn_model

    drawn = _drawn_model(model_xml) if model_xml else None
    if drawn is None or (drawn.nq, drawn.nbody) != (model.nq, model.nbody):
        return model
    return drawn


class FrameRenderer:
    """Frames (height, width, 3) uint8 of a flyer's pose, the camera following its thorax."""

    def __init__(self, model, width: int, height: int, scale: float = 1.0):
        from tombo.export.gl import choose_gl

        choose_gl()
        import mujoco

        from tombo.export import video

        self.video = video
        self.model = copy.deepcopy(model)
        video._tune_visual(self.model, width, height)
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, height, width,
                                        max_geom=6 * video.MAX_PATH_POINTS + 500)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_FOG] = 1
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = video.FOLLOW_DISTANCE * scale
        self.camera.azimuth, self.camera.elevation = video.AZIMUTH, video.ELEVATION
        self.height = height

    def frame(self, qpos: np.ndarray, path: list[np.ndarray], t: float,
              plan: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """The flyer at ``qpos`` at time ``t`` [s], its ``path`` (thorax positions so far)
        drawn behind it, and the path it follows (``plan``: times, points) in tombo fly's
        colours."""
        import mujoco

        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)  # positions only: no plugin runs
        mujoco.mj_camlight(self.model, self.data)
        self.camera.lookat[:] = qpos[:3]
        self.renderer.update_scene(self.data, camera=self.camera)
        points = np.array(path[-self.video.MAX_PATH_POINTS:])
        if len(points) > 1:
            times = np.arange(len(points), dtype=float)
            self.video.draw_path(self.renderer.scene, times, points, times[-1],
                                 max(1.5, 3.0 * self.height / 480))
        if plan is not None:  # (after the flown trail: a long plan may fill the scene)
            self.video.draw_path(self.renderer.scene, *plan, t,
                                 max(1.5, 3.0 * self.height / 480), self.video.PLANNED_COLORS)
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()
