"""Offscreen pictures of the robot: a render-only copy of the scene and a frame renderer.

The physics model (`model.build_model`) has no camera, texture or extra light, and stays so: the
visual elements are added here to a copy of the same MjSpec at load time, so the simulator and
training never pay for them and their dynamics cannot change (tests/anymal_bringup/test_video.py
compares every dynamics array of the two models). A frame is a pure function of a state: qpos
is written into the render model and `mj_forward` places bodies and the tracking camera; nothing
is simulated. The GL backend is MUJOCO_GL's; EGL (headless) when it is unset and there is no
display.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from anymal_sim import constants
from anymal_sim.model import HeightField, build_spec

TRACK_CAMERA: str = "track"
GROUND_MATERIAL: str = "ground_grid"
# Default frame size: multiples of 16 (H.264 macroblocks); 480 x 272 renders in ~20 ms on a
# loaded 2-core machine with Mesa's software GL (no MSAA, shadows or reflections; 90 ms with).
FRAME_WIDTH_PX: int = 480
FRAME_HEIGHT_PX: int = 272
GROUND_HALF_SIZE_M: float = 100.0
# Ground tint by friction: mu = 0 is ice blue, mu >= 1 is dry asphalt grey-brown.
ICE_RGB: tuple[float, float, float] = (0.62, 0.82, 1.0)
DRY_RGB: tuple[float, float, float] = (0.62, 0.52, 0.42)
# Tracking camera offset from the robot's centre of mass (m, world frame): left side, a little
# ahead, looking back at the robot and 25 deg down (the horizon at the top edge: no sky, which
# MuJoCo draws black without a skybox), so the legs of a forward walk are visible.
CAMERA_OFFSET_M: tuple[float, float, float] = (0.5, 1.9, 0.9)


def _look_at_quat(offset: np.ndarray) -> np.ndarray:
    """Camera quaternion (w, x, y, z) looking from `offset` at the origin, world z up."""
    forward = -offset / np.linalg.norm(offset)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    # A MuJoCo camera looks along its -z axis with +y up: columns (x, y, z) = (right, up, -fwd).
    mat = np.stack([right, up, -forward], axis=1)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.ravel())
    return quat


def build_render_spec(
    terrain: HeightField | None = None,
    width: int = FRAME_WIDTH_PX,
    height: int = FRAME_HEIGHT_PX,
) -> mujoco.MjSpec:
    """The physics scene plus a checker floor, a directional light and a tracking camera.

    The offscreen buffer is exactly the frame size: software GL clears the whole buffer every
    frame, and a 1920 x 1080 buffer cost ~10 ms per frame whatever the frame size.
    """
    spec = build_spec(terrain=terrain)
    spec.visual.global_.offwidth = width
    spec.visual.global_.offheight = height
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    # No multisampling: 4x MSAA (MuJoCo's default) makes a software-GL frame 4x slower. Coarser
    # cylinders/spheres (16 slices, 8 stacks; default 28, 16) save ~10 % of a frame's CPU.
    spec.visual.quality.offsamples = 0
    spec.visual.quality.numslices = 16
    spec.visual.quality.numstacks = 8
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.95, 0.95, 0.95],
        rgb2=[0.75, 0.75, 0.75],
        mark=mujoco.mjtMark.mjMARK_EDGE,
        markrgb=[0.3, 0.3, 0.3],
        width=256,
        height=256,
    )
    material = spec.add_material(name=GROUND_MATERIAL, texrepeat=[1.0, 1.0], texuniform=True)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    ground = spec.geom(constants.GROUND_GEOM)
    if ground.type == mujoco.mjtGeom.mjGEOM_PLANE:
        # A plane's size is only drawn (it collides as an infinite plane either way): a finite
        # 200 m square of 20 x 20 quads costs ~40 % less per frame than MuJoCo's infinite one.
        ground.size = [GROUND_HALF_SIZE_M, GROUND_HALF_SIZE_M, GROUND_HALF_SIZE_M / 10]
    ground.material = GROUND_MATERIAL
    ground.rgba = [*DRY_RGB, 1.0]  # a non-default geom rgba overrides the material's: tint it
    world = spec.worldbody
    for light in world.lights:  # the physics scene's spot light: one light is enough and each
        light.active = False  # costs per pixel in software GL (~30 % of a frame)
    world.add_light(
        name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, dir=[0.3, -0.4, -1.0],
        diffuse=[0.6, 0.6, 0.6], castshadow=False,
    )  # fmt: skip
    offset = np.asarray(CAMERA_OFFSET_M)
    com0 = np.array([0.0, 0.0, constants.SPAWN_HEIGHT_M])  # trackcom keeps the offset of qpos0
    world.add_camera(
        name=TRACK_CAMERA,
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=(com0 + offset).tolist(),
        quat=_look_at_quat(offset).tolist(),
        fovy=45.0,
    )
    return spec


def build_render_model(
    terrain: HeightField | None = None,
    width: int = FRAME_WIDTH_PX,
    height: int = FRAME_HEIGHT_PX,
) -> mujoco.MjModel:
    """Compile the render-only scene (same bodies, joints and geoms as the physics model)."""
    spec = build_render_spec(terrain, width, height)
    model = spec.compile()
    if terrain is not None:
        h = np.asarray(terrain.heights_m, dtype=np.float64)
        lo, span = float(h.min()), max(float(h.max() - h.min()), 1e-6)
        model.hfield_data[:] = ((h - lo) / span).ravel().astype(np.float32)
    return model


def friction_rgb(mu: float) -> np.ndarray:
    """Ground tint for a Coulomb coefficient (grey-neutral when unknown, i.e. NaN)."""
    if not np.isfinite(mu):
        return np.array([0.8, 0.8, 0.8])
    a = float(np.clip(mu, 0.0, 1.0))
    return (1 - a) * np.asarray(ICE_RGB) + a * np.asarray(DRY_RGB)


def _prefer_headless_gl() -> None:
    """Use EGL when the user chose no MUJOCO_GL and there is no display.

    MuJoCo picks its GL backend from MUJOCO_GL when `mujoco` is first imported (GLFW if unset,
    which needs a display), long before a renderer is made; so the choice is switched here.
    """
    from mujoco.rendering.classic import gl_context

    if os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY"):
        return
    try:
        from mujoco.egl import GLContext
    except (ImportError, OSError, AttributeError):
        return
    gl_context.GLContext = GLContext
    os.environ["MUJOCO_GL"] = "egl"


class FrameRenderer:
    """Render (H, W, 3) uint8 frames of robot states from the tracking camera.

    Args:
        width: frame width in pixels.
        height: frame height in pixels.
        terrain: height field of the run, if any.

    """

    def __init__(
        self,
        width: int = FRAME_WIDTH_PX,
        height: int = FRAME_HEIGHT_PX,
        terrain: HeightField | None = None,
    ) -> None:
        _prefer_headless_gl()
        self.model = build_render_model(terrain, width, height)
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, height, width)
        m = self.model
        self._joint_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in constants.JOINT_NAMES])
        self._ground = m.geom(constants.GROUND_GEOM).id
        self._camera = m.camera(TRACK_CAMERA).id

    def set_state(
        self, base_pos_w: np.ndarray, base_quat_wxyz: np.ndarray, joint_pos_rad: np.ndarray
    ) -> None:
        """Place the robot (kinematics only: no contact forces, no time step)."""
        d = self.data
        d.qpos[0:3] = base_pos_w
        d.qpos[3:7] = np.asarray(base_quat_wxyz) / np.linalg.norm(base_quat_wxyz)
        d.qpos[self._joint_qpos] = joint_pos_rad
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)  # subtree centre of mass: the trackcom camera needs it
        mujoco.mj_camlight(self.model, d)

    def render(self, mu: float = float("nan")) -> np.ndarray:
        """The current state seen from the tracking camera, ground tinted by `mu`."""
        self.model.geom_rgba[self._ground, 0:3] = friction_rgb(mu)
        self.renderer.update_scene(self.data, camera=self._camera)
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # 2x faster in software GL
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()
