"""The sensor rig of the synthetic ego: nuScenes' six cameras and LIDAR_TOP, with the real calibration.

Figures are those of a real nuScenes log (n015-2018-07-24-11-22-45+0800, scene-0061): camera intrinsics at
1600 x 900 px and sensor-to-ego extrinsics (ego frame: rear-axle origin, x forward, y left, z up; camera frame:
x right, y down, z forward). Intrinsics are scaled to the rendered image size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CAMERAS = ("CAM_FRONT", "CAM_FRONT_RIGHT", "CAM_FRONT_LEFT", "CAM_BACK", "CAM_BACK_LEFT", "CAM_BACK_RIGHT")
LIDAR = "LIDAR_TOP"
NATIVE_SIZE = (1600, 900)  # (W, H) [px] of the real cameras

# (fx = fy, cx, cy) [px] at NATIVE_SIZE
_INTRINSICS = {
    "CAM_FRONT": (1266.417203046554, 816.2670197447984, 491.50706579294757),
    "CAM_FRONT_RIGHT": (1260.8474446004698, 807.968244525554, 495.3344268742088),
    "CAM_FRONT_LEFT": (1272.5979470598488, 826.6154927353808, 479.75165386361925),
    "CAM_BACK": (809.2209905677063, 829.2196003259838, 481.77842384512485),
    "CAM_BACK_LEFT": (1256.7414812095406, 792.1125740759628, 492.7757465151356),
    "CAM_BACK_RIGHT": (1259.5137405846733, 807.2529053838625, 501.19579884916527),
}
# sensor -> ego rotation matrix rows and translation [m]
_EXTRINSICS = {
    "CAM_FRONT": (
        ((0.005684778559952974, -0.005636667832732201, 0.9999679327011108),
         (-0.9999834895133972, -0.0008371152798645198, 0.0056801484897732735),
         (0.000805071322247386, -0.9999837875366211, -0.005641333758831024)),
        (1.7007912397384644, 0.01594563201069832, 1.5109575986862183)),
    "CAM_FRONT_RIGHT": (
        ((-0.8329295516014099, -9.94603760773316e-06, 0.5533789992332458),
         (-0.55330491065979, 0.016378816217184067, -0.8328177332878113),
         (-0.009055409580469131, -0.9998658299446106, -0.013647902756929398)),
        (1.5508477687835693, -0.4934048056602478, 1.4957480430603027)),
    "CAM_FRONT_LEFT": (
        ((0.8207583427429199, -0.00034143668017350137, 0.5712754130363464),
         (-0.5712715983390808, 0.0032195018138736486, 0.8207547664642334),
         (-0.002119458047673106, -0.9999947547912598, 0.0024473799858242273)),
        (1.5238779783248901, 0.4946313500404358, 1.5093282461166382)),
    "CAM_BACK": (
        ((0.002421709941700101, -0.016753608360886574, -0.99985671043396),
         (0.9999890923500061, -0.0039591072127223015, 0.0024883693549782038),
         (-0.004000229295343161, -0.9998518228530884, 0.016743836924433708)),
        (0.02832603082060814, 0.0034513676073402166, 1.5791034698486328)),
    "CAM_BACK_LEFT": (
        ((0.9477603435516357, 0.008665721863508224, -0.31886550784111023),
         (0.31896114349365234, -0.01397630013525486, 0.947664737701416),
         (0.0037556388415396214, -0.9998647570610046, -0.016010211780667305)),
        (1.0356910228729248, 0.4847950339317322, 1.5909701585769653)),
    "CAM_BACK_RIGHT": (
        ((-0.9347755312919617, 0.015875838696956635, -0.35488399863243103),
         (0.35507455468177795, 0.011370494961738586, -0.9347688555717468),
         (-0.010805031284689903, -0.9998093247413635, -0.01626596786081791)),
        (1.0148781538009644, -0.4805682301521301, 1.562395453453064)),
    LIDAR: (
        ((0.0020332718268036842, 0.9997040629386902, 0.024241721257567406),
         (-0.9999805092811584, 0.0021756570786237717, -0.00584863917902112),
         (-0.005899650044739246, -0.02422935888171196, 0.9996890425682068)),
        (0.9437130093574524, 0.0, 1.8402299880981445)),
}


@dataclass(frozen=True)
class Sensor:
    channel: str
    modality: str  # "camera" or "lidar"
    rotation: tuple[float, float, float, float]  # sensor -> ego quaternion (w, x, y, z)
    translation: tuple[float, float, float]  # [m] sensor origin in the ego frame
    intrinsic: tuple[tuple[float, ...], ...]  # (3, 3) [px] at the rendered size; empty for the lidar

    def to_ego(self) -> np.ndarray:
        """(4, 4) sensor frame -> ego frame."""
        from pyquaternion import Quaternion

        m = np.eye(4)
        m[:3, :3] = Quaternion(self.rotation).rotation_matrix
        m[:3, 3] = self.translation
        return m


def _quat(rows) -> tuple[float, float, float, float]:
    from pyquaternion import Quaternion

    r = np.asarray(rows, dtype=np.float64)
    u, _, vt = np.linalg.svd(r)  # re-orthonormalise the float32 figures
    q = Quaternion(matrix=u @ vt)
    q = q if q.w >= 0 else -q
    return (float(q.w), float(q.x), float(q.y), float(q.z))


def rig(image_size: tuple[int, int]) -> list[Sensor]:
    """The seven sensors, camera intrinsics scaled to `image_size` (W, H) [px]."""
    w, h = image_size
    sx, sy = w / NATIVE_SIZE[0], h / NATIVE_SIZE[1]
    out = []
    for ch in CAMERAS:
        f, cx, cy = _INTRINSICS[ch]
        k = ((f * sx, 0.0, cx * sx), (0.0, f * sy, cy * sy), (0.0, 0.0, 1.0))
        rot, t = _EXTRINSICS[ch]
        out.append(Sensor(ch, "camera", _quat(rot), t, k))
    rot, t = _EXTRINSICS[LIDAR]
    out.append(Sensor(LIDAR, "lidar", _quat(rot), t, ()))
    return out
