"""A small SVG path reader: the outline of the first <path> (or a `d` string) as vertices.

Supports the path commands M, L, H, V, C, S, Q, T and Z, absolute and relative;
curves are sampled. Units are taken as mm. Arcs (A) are not supported: convert
them to curves in the drawing program.
"""

from __future__ import annotations

import re

import numpy as np
from defusedxml import ElementTree as ET

_TOKEN = re.compile(r"[MmLlHhVvCcSsQqTtZzAa]|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def path_from_svg(text: str) -> str:
    """The `d` attribute of the first <path> element of an SVG document (parsed with
    defusedxml: entity expansion and external references are refused)."""
    root = ET.fromstring(text)
    for el in root.iter():
        if el.tag.rsplit("}", 1)[-1] == "path" and el.get("d"):
            return str(el.get("d"))
    raise ValueError("the SVG has no <path> element with a 'd' attribute")


def path_vertices(d: str, samples_per_curve: int = 16) -> np.ndarray:
    """Vertices (n, 2) of the first closed subpath of an SVG path string."""
    tokens = _TOKEN.findall(d)
    if not tokens:
        raise ValueError("the SVG path is empty")
    pts: list[tuple[float, ...]] = []
    i = 0
    cmd = ""
    cur = np.zeros(2)
    start = np.zeros(2)
    last_ctrl: np.ndarray | None = None
    t = np.linspace(0, 1, samples_per_curve + 1)[1:]

    def num() -> float:
        nonlocal i
        if i >= len(tokens) or tokens[i].isalpha():
            raise ValueError(f"the SVG path ends early after command {cmd!r}")
        v = float(tokens[i])
        i += 1
        return v

    while i < len(tokens):
        if tokens[i].isalpha():
            cmd = tokens[i]
            i += 1
            if cmd in "Zz":
                break
            if cmd in "Aa":
                raise ValueError("SVG arcs (A) are not supported; convert them to curves")
        elif not cmd:
            raise ValueError("the SVG path must start with a command")
        rel = cmd.islower()
        c = cmd.upper()
        base = cur if rel else np.zeros(2)
        if c == "M":
            cur = base + np.array([num(), num()])
            start = cur.copy()
            pts.append((float(cur[0]), float(cur[1])))
            cmd = "l" if rel else "L"
            last_ctrl = None
        elif c == "L":
            cur = base + np.array([num(), num()])
            pts.append((float(cur[0]), float(cur[1])))
            last_ctrl = None
        elif c == "H":
            cur = np.array([(cur[0] if rel else 0.0) + num(), cur[1]])
            pts.append((float(cur[0]), float(cur[1])))
            last_ctrl = None
        elif c == "V":
            cur = np.array([cur[0], (cur[1] if rel else 0.0) + num()])
            pts.append((float(cur[0]), float(cur[1])))
            last_ctrl = None
        elif c in "CS":
            if c == "C":
                c1 = base + np.array([num(), num()])
            else:
                c1 = 2 * cur - last_ctrl if last_ctrl is not None else cur.copy()
            c2 = base + np.array([num(), num()])
            end = base + np.array([num(), num()])
            curve = (
                ((1 - t) ** 3)[:, None] * cur
                + (3 * (1 - t) ** 2 * t)[:, None] * c1
                + (3 * (1 - t) * t**2)[:, None] * c2
                + (t**3)[:, None] * end
            )
            pts.extend(map(tuple, curve))
            last_ctrl, cur = c2, end
        elif c in "QT":
            if c == "Q":
                q = base + np.array([num(), num()])
            else:
                q = 2 * cur - last_ctrl if last_ctrl is not None else cur.copy()
            end = base + np.array([num(), num()])
            curve = (
                ((1 - t) ** 2)[:, None] * cur
                + (2 * (1 - t) * t)[:, None] * q
                + (t**2)[:, None] * end
            )
            pts.extend(map(tuple, curve))
            last_ctrl, cur = q, end
    del start
    v = np.array(pts, dtype=np.float64)
    if len(v) >= 2 and np.allclose(v[0], v[-1]):
        v = v[:-1]
    if len(v) < 3:
        raise ValueError("the SVG path has fewer than 3 points")
    return v
