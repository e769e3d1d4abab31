"""Geometry of the iCub fingertip (FTX2 board).

Source: robotology electronics-boards-public, sensor-boards/ftx2/README.md, as
gathered in the project's hardware notes. Positions are in mm in the fingertip
frame, whose origin is the fingertip support's rotation axis; stated precision
about 0.5 mm. The fingertip axis is x (the tip is at negative x), the pad faces +y.

The inner support is modelled from these positions: a cylinder of radius 4.4 mm
about the x axis (taxels 1, 6 lie at y = 4.4; taxels 0, 2, 5, 7 at radius 4.39)
capped by a hemisphere of the same radius centred at x = -16.5 mm (taxels 8-11
lie on it: taxel 11 at (-20.9, 0, 0), taxel 9 at radius 4.4 from (-16.5, 0, 0)).
Over the PCB lies the ~2 mm silicone-foam dielectric, so the outer surface has a
radius of 6.4 mm (the fingertip is about 13 mm wide and 14.5 mm long).
"""

from __future__ import annotations

import numpy as np

N_TAXELS = 12

#: Taxel centres on the PCB, mm, fingertip frame (FTX2 table).
TAXEL_POSITIONS_MM = np.array(
    [
        (-10.3, 2.2, -3.8),
        (-10.3, 4.4, 0.0),
        (-10.3, 2.2, 3.8),
        (-12.5, -1.4, 4.4),
        (-12.5, -1.4, -4.4),
        (-14.1, 2.2, 3.8),
        (-14.1, 4.4, 0.0),
        (-14.1, 2.2, -3.8),
        (-18.7, 1.6, -2.5),
        (-18.7, 3.15, 0.0),
        (-18.7, 1.6, 2.5),
        (-20.9, 0.0, 0.0),
    ],
    dtype=np.float64,
)

#: Outward unit normals of the taxels, fingertip frame (FTX2 table).
TAXEL_NORMALS = np.array(
    [
        (0.0, 0.5, -0.866),
        (0.0, 1.0, 0.0),
        (0.0, 0.5, 0.866),
        (0.0, 0.0, 1.0),
        (0.0, 0.0, -1.0),
        (0.0, 0.5, 0.866),
        (0.0, 1.0, 0.0),
        (0.0, 0.5, -0.866),
        (-0.5, 0.4717, -0.7263),
        (-0.5, 0.866, 0.0),
        (-0.5, 0.4717, 0.7263),
        (-1.0, 0.0, 0.0),
    ],
    dtype=np.float64,
)

TAXEL_DIAMETER_MM = 4.0
DIELECTRIC_MM = 2.0
CORE_RADIUS_MM = 4.4
TIP_CENTRE_X_MM = -16.5
BASE_X_MM = -8.4  # 14.5 mm from the tip's end at x = -22.9
OUTER_RADIUS_MM = CORE_RADIUS_MM + DIELECTRIC_MM


def taxel_surface_points(dielectric_mm: float = DIELECTRIC_MM) -> np.ndarray:
    """Points on the outer skin right above each taxel centre (n_taxels, 3), mm."""
    normals = TAXEL_NORMALS / np.linalg.norm(TAXEL_NORMALS, axis=1, keepdims=True)
    return np.asarray(TAXEL_POSITIONS_MM + dielectric_mm * normals)


def outer_surface(spacing_mm: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample the fingertip's outer skin: points (n, 3), outward normals (n, 3), areas (n,).

    The cylinder part spans x from the hemisphere's centre to the base; the cap is
    the hemisphere at the tip. Sampling is roughly uniform at `spacing_mm`.
    """
    r = OUTER_RADIUS_MM
    pts: list[np.ndarray] = []
    nrm: list[np.ndarray] = []
    area: list[np.ndarray] = []
    # Cylinder about the x axis, azimuth phi measured from +y (the pad) toward +z.
    n_x = max(2, round((BASE_X_MM - TIP_CENTRE_X_MM) / spacing_mm))
    dx = (BASE_X_MM - TIP_CENTRE_X_MM) / n_x
    xs = TIP_CENTRE_X_MM + dx * (np.arange(n_x) + 0.5)
    n_phi = max(8, round(2 * np.pi * r / spacing_mm))
    dphi = 2 * np.pi / n_phi
    phis = -np.pi + dphi * (np.arange(n_phi) + 0.5)
    xx, pp = np.meshgrid(xs, phis, indexing="ij")
    normal = np.stack([np.zeros_like(pp), np.cos(pp), np.sin(pp)], axis=-1).reshape(-1, 3)
    pts.append(np.column_stack([xx.ravel(), r * normal[:, 1], r * normal[:, 2]]))
    nrm.append(normal)
    area.append(np.full(xx.size, dx * r * dphi))
    # Hemisphere toward -x: polar angle a from the -x axis, azimuth b about x.
    n_a = max(4, round(0.5 * np.pi * r / spacing_mm))
    da = 0.5 * np.pi / n_a
    for a in da * (np.arange(n_a) + 0.5):
        ring = 2 * np.pi * r * np.sin(a)
        n_b = max(3, round(ring / spacing_mm))
        db = 2 * np.pi / n_b
        b = -np.pi + db * (np.arange(n_b) + 0.5)
        normal = np.column_stack(
            [-np.cos(a) * np.ones_like(b), np.sin(a) * np.cos(b), np.sin(a) * np.sin(b)]
        )
        pts.append(np.array([TIP_CENTRE_X_MM, 0.0, 0.0]) + r * normal)
        nrm.append(normal)
        area.append(np.full(n_b, r * r * np.sin(a) * da * db))
    return np.vstack(pts), np.vstack(nrm), np.concatenate(area)


def pad_down_rotation(pitch_deg: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    """Rotation from the fingertip frame to the world frame (3, 3).

    With no pitch or roll the pad (+y) faces the object (world -z), the fingertip
    axis lies along world x and its lateral axis (+z) along world y. `pitch_deg`
    raises the tip (positive) or lowers it; `roll_deg` turns the pad about the axis.
    """
    # Base: fingertip x -> world x, fingertip y -> world -z, fingertip z -> world y.
    base = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    p = np.radians(pitch_deg)
    r = np.radians(roll_deg)
    pitch = np.array([[np.cos(p), 0.0, np.sin(p)], [0.0, 1.0, 0.0], [-np.sin(p), 0.0, np.cos(p)]])
    roll = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(r), -np.sin(r)], [0.0, np.sin(r), np.cos(r)]])
    return np.asarray(pitch @ base @ roll)
