"""The 3D scene: the robot from its MJCF geoms, the floor, footprints, markers, the push arrow.

The robot is drawn from the MuJoCo model's visual geoms (box, capsule, cylinder, sphere,
ellipsoid, and meshes from MuJoCo's own mesh data: the STL/OBJ files a URDF names, already
loaded, centred and scaled by MuJoCo; colours from `geom_rgba` or the geom's material) as
trimesh meshes, one scene frame per body; `SceneView.update` moves every frame and marker from
one `Snapshot`, inside one `server.atomic()` batch. Collision-only geoms (group 3, the sole
contact spheres) and the floor plane are not drawn. Footprint markers have the robot's foot size
(`SceneView.set_robot`).
"""

from __future__ import annotations

import mujoco
import numpy as np
import trimesh
import viser

from dcm_stepping.demo.sim.snapshot import Snapshot

FOOT_SIZE_M = (0.2, 0.1)
N_FOOTPRINTS = 8
PUSH_ARROW_M_PER_N = 0.004
PELVIS_HALF_WIDTH_M = 0.17
MARKER_HEIGHT_M = 0.045  # ground-plane points (DCM, CoP) drawn just above the soles' top
COLORS = {
    "planned": (70, 130, 230),
    "adjusted": (245, 140, 20),
    "com": (240, 200, 0),
    "dcm": (220, 30, 30),
    "dcm_desired": (30, 170, 60),
    "cop": (170, 40, 200),
    "push": (230, 40, 40),
    "drag": (250, 200, 30),
    "reachable": (245, 140, 20),
    "capture": (30, 170, 60),  # where landing returns the DCM, meeting the reachable region
    "capture_lost": (220, 30, 30),  # ... not meeting it: a fall is expected
}
POINT_REGION_HALF_M = 0.015  # a point foot's capture region (a point, a segment) drawn this wide
REGION_HEIGHT_M = 0.003


def region_segments(vertices_world: np.ndarray) -> np.ndarray:
    """The closed outline of a floor polygon as line segments (k, 2, 3), just above the floor."""
    k = len(vertices_world)
    points = np.column_stack((vertices_world, np.full(k, REGION_HEIGHT_M)))
    return np.stack((points, np.roll(points, -1, axis=0)), axis=1).astype(np.float32)


def capture_outline(vertices_world: np.ndarray) -> np.ndarray:
    """The capture region's outline; a point or a segment (a point foot) as a small box."""
    if len(vertices_world) >= 3:
        return region_segments(vertices_world)
    lo = vertices_world.min(axis=0) - POINT_REGION_HALF_M
    hi = vertices_world.max(axis=0) + POINT_REGION_HALF_M
    return region_segments(np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]]))


def mujoco_mesh(model: mujoco.MjModel, mesh_id: int) -> trimesh.Trimesh:
    """MuJoCo's mesh `mesh_id` (vertices in the geom's frame) as a trimesh."""
    v0, nv = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
    f0, nf = model.mesh_faceadr[mesh_id], model.mesh_facenum[mesh_id]
    return trimesh.Trimesh(
        vertices=model.mesh_vert[v0 : v0 + nv].astype(float),
        faces=model.mesh_face[f0 : f0 + nf],
        process=False,
    )


def geom_color(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """The geom's RGBA: its material's when it has one, else `geom_rgba`."""
    material = int(model.geom_matid[geom])
    return model.mat_rgba[material] if material >= 0 else model.geom_rgba[geom]


def geom_mesh(
    geom_type: int,
    size: np.ndarray,
    rgba: np.ndarray,
    model: mujoco.MjModel | None = None,
    mesh_id: int = -1,
) -> trimesh.Trimesh | None:
    """A trimesh of one MuJoCo geom in its own frame, coloured; None for unsupported types
    (a mesh geom needs `model` and its `mesh_id`)."""
    t = mujoco.mjtGeom
    if geom_type == t.mjGEOM_MESH and model is not None and mesh_id >= 0:
        mesh = mujoco_mesh(model, mesh_id)
    elif geom_type == t.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2.0 * size[:3])
    elif geom_type == t.mjGEOM_CAPSULE:
        mesh = trimesh.creation.capsule(height=2.0 * size[1], radius=size[0], count=[16, 16])
    elif geom_type == t.mjGEOM_CYLINDER:
        mesh = trimesh.creation.cylinder(radius=size[0], height=2.0 * size[1], sections=24)
    elif geom_type == t.mjGEOM_SPHERE:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    elif geom_type == t.mjGEOM_ELLIPSOID:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        mesh.apply_scale(size[:3])
    else:
        return None
    material = trimesh.visual.material.PBRMaterial(
        baseColorFactor=np.clip(np.round(255 * rgba), 0, 255).astype(np.uint8),
        metallicFactor=0.0,
        roughnessFactor=0.9,
    )
    mesh.visual = trimesh.visual.TextureVisuals(material=material)
    return mesh


class RobotMeshes:
    """One scene frame per MuJoCo body, holding that body's visual geoms."""

    def __init__(self, server: viser.ClientHandle, model: mujoco.MjModel, root: str) -> None:
        self.root = root
        self.frames: dict[int, viser.FrameHandle] = {}
        self.meshes: list = []
        for body in range(1, model.nbody):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"
            self.frames[body] = server.scene.add_frame(f"{root}/{name}", show_axes=False)
        for geom in range(model.ngeom):
            body = int(model.geom_bodyid[geom])
            rgba = geom_color(model, geom)
            if body == 0 or model.geom_group[geom] >= 3 or rgba[3] <= 0:
                continue
            mesh = geom_mesh(
                int(model.geom_type[geom]),
                model.geom_size[geom],
                rgba,
                model,
                int(model.geom_dataid[geom]),
            )
            if mesh is None:
                continue
            frame_name = self.frames[body].name
            self.meshes.append(
                server.scene.add_mesh_trimesh(
                    f"{frame_name}/geom{geom}",
                    mesh,
                    position=tuple(model.geom_pos[geom]),
                    wxyz=tuple(model.geom_quat[geom]),
                )
            )

    def update(self, snapshot: Snapshot) -> None:
        positions, wxyz = snapshot.bodies.positions_world, snapshot.bodies.wxyz_world
        for body, frame in self.frames.items():
            frame.position = positions[body]
            frame.wxyz = wxyz[body]

    def remove(self) -> None:
        for frame in self.frames.values():
            frame.remove()


def _arrow_points(tip: np.ndarray, force: np.ndarray) -> np.ndarray:
    """An arrow that ends at `tip` and points along `force` (length grows with the force)."""
    norm = float(np.linalg.norm(force))
    length = min(0.25 + PUSH_ARROW_M_PER_N * norm, 1.5)
    start = tip - length * force / max(norm, 1e-9)
    return np.array([[start, tip]], dtype=np.float32)


class SceneView:
    """Everything in the 3D view besides the robot, and the robot itself."""

    def __init__(self, server: viser.ClientHandle, root: str = "") -> None:
        """`root`: a scene frame to draw under (the twin view's robot B); "" draws the floor."""
        self.server = server  # one page's scene (`client.scene`); a server's would do too
        self.root = root
        scene = server.scene
        if not root:
            scene.set_up_direction("+z")
            scene.configure_environment_map("warehouse", environment_intensity=0.35)
            scene.add_grid("/floor", width=40.0, height=40.0, cell_size=0.1, section_size=1.0)
        self.robot: RobotMeshes | None = None
        self.robot_name = ""
        self.foot_size_m: tuple[float, float] | None = None
        self.planned: list = []
        self.adjusted = None
        self._add_footprints(FOOT_SIZE_M)
        self.region = scene.add_line_segments(  # where the swing foot may land
            f"{self.root}/footprints/reachable",
            np.zeros((1, 2, 3), dtype=np.float32),
            COLORS["reachable"],
            thickness=0.008,
            visible=False,
        )
        self.capture = scene.add_line_segments(  # where landing returns the DCM (Eq. 6-7)
            f"{self.root}/footprints/capture",
            np.zeros((1, 2, 3), dtype=np.float32),
            COLORS["capture"],
            thickness=0.008,
            visible=False,
        )
        self.capture_lost = False
        self.com = scene.add_icosphere(f"{self.root}/markers/com", 0.045, COLORS["com"])
        self.dcm = scene.add_icosphere(f"{self.root}/markers/dcm", 0.035, COLORS["dcm"])
        self.dcm_desired = scene.add_icosphere(
            f"{self.root}/markers/dcm_desired", 0.035, COLORS["dcm_desired"]
        )
        self.cop = scene.add_icosphere(f"{self.root}/markers/cop", 0.025, COLORS["cop"])
        self.pendulum = scene.add_line_segments(  # the LIPM's massless leg, CoP to CoM (Eq. 1)
            f"{self.root}/markers/pendulum", np.zeros((1, 2, 3)), COLORS["com"], thickness=0.008
        )
        zero_arrow = np.zeros((1, 2, 3), dtype=np.float32)
        zero_arrow[0, 1, 0] = 1.0
        self.push_arrow = scene.add_arrows(
            f"{self.root}/push",
            zero_arrow,
            COLORS["push"],
            shaft_radius=0.015,
            head_radius=0.04,
            visible=False,
        )
        self.drag_arrow = scene.add_arrows(
            f"{self.root}/drag",
            zero_arrow,
            COLORS["drag"],
            shaft_radius=0.012,
            head_radius=0.035,
            visible=False,
        )

    def _add_footprints(self, foot_size_m: tuple[float, float]) -> None:
        """The planned and adjusted footprint markers, `foot_size_m` (length, width) in size."""
        for box in (*self.planned, self.adjusted):
            if box is not None:
                box.remove()
        scene = self.server.scene
        self.foot_size_m = foot_size_m
        self.planned = [
            scene.add_box(
                f"{self.root}/footprints/planned{k}",
                COLORS["planned"],
                (*foot_size_m, 0.004),
                opacity=0.55,
                visible=False,
            )
            for k in range(N_FOOTPRINTS)
        ]
        self.adjusted = scene.add_box(
            f"{self.root}/footprints/adjusted",
            COLORS["adjusted"],
            (*foot_size_m, 0.008),
            opacity=0.85,
            visible=False,
        )

    def set_robot(
        self, name: str, model: mujoco.MjModel, foot_size_m: tuple[float, float] = FOOT_SIZE_M
    ) -> RobotMeshes:
        """Draw robot `name` from `model`; footprints of `foot_size_m` (length, width; a point
        foot gets a small square)."""
        if self.robot is not None:
            self.robot.remove()
        self.robot = RobotMeshes(self.server, model, f"{self.root}/robot_{name}")
        self.robot_name = name
        size = (max(foot_size_m[0], 0.03), max(foot_size_m[1], 0.03))
        if size != self.foot_size_m:
            self._add_footprints(size)
        return self.robot

    def update(self, snapshot: Snapshot) -> None:
        """Move everything to `snapshot` (the caller batches this in `server.atomic()`)."""
        if self.robot is not None and snapshot.robot == self.robot_name:  # not mid-switch
            self.robot.update(snapshot)
        footprints = snapshot.footprints_planned_world
        for k, box in enumerate(self.planned):
            show = k < len(footprints)
            if show:
                box.position = (footprints[k, 0], footprints[k, 1], 0.002)
            box.visible = show
        landing = snapshot.landing_adjusted_world
        if landing is not None:
            self.adjusted.position = (landing[0], landing[1], 0.005)
        self.adjusted.visible = landing is not None
        region = snapshot.reachable_region_world
        if region is not None:
            self.region.points = region_segments(region)
        self.region.visible = region is not None
        capture = snapshot.capture_region_world
        if capture is not None:
            self.capture.points = capture_outline(capture)
            if snapshot.fall_expected != self.capture_lost:
                self.capture_lost = snapshot.fall_expected
                color = COLORS["capture_lost" if self.capture_lost else "capture"]
                self.capture.colors = np.array(color, dtype=np.uint8)
        self.capture.visible = capture is not None
        self.com.position = snapshot.com_world
        self.dcm.position = (*snapshot.dcm_world, MARKER_HEIGHT_M)
        self.dcm_desired.position = (*snapshot.dcm_desired_world, MARKER_HEIGHT_M)
        cop = (*snapshot.cop_world, MARKER_HEIGHT_M)
        self.cop.position = cop
        self.pendulum.points = np.array([[cop, snapshot.com_world]], dtype=np.float32)
        force = snapshot.push_force_world
        pushing = bool(np.linalg.norm(force) > 1e-6)
        if pushing:  # the arrow ends at the pelvis' surface
            tip = snapshot.push_point_world - PELVIS_HALF_WIDTH_M * force / np.linalg.norm(force)
            self.push_arrow.points = _arrow_points(tip, force)
        self.push_arrow.visible = pushing

    def show_drag(self, tip: np.ndarray | None, force: np.ndarray | None) -> None:
        """The push a drag on the robot would apply (None: hide)."""
        if tip is None or force is None or np.linalg.norm(force) < 1e-6:
            self.drag_arrow.visible = False
            return
        self.drag_arrow.points = _arrow_points(tip, force)
        self.drag_arrow.visible = True
