"""A physical model of one tap of the iCub fingertip on a flat object's edge.

docs/simulator.md gives the equations and the reasoning behind each default.
In short, for a tap at fingertip position x (world x-y, mm):

1. Indentation. The pad's outer skin, sampled at points u with height h(u) above
   its lowest point, descends to depth delta(t) below the object's top surface:
   i(u, t) = max(0, delta(t) - h(u)) where u lies over the object, else 0.
2. Surface pressure. p(u, t) = E * i(u, t) * (1 + kappa * exp(sd(u) / lambda)),
   sd(u) <= 0 the signed distance to the outline: pressure concentrates at the edge.
3. Spreading and integration. The foam spreads each surface load to the PCB with
   the Boussinesq kernel of a layer of thickness T, 3 T^3 / (2 pi D^5); the outer
   conductive skin, a stretched membrane, carries a share beta of the load further,
   as a Gaussian of width sigma_skin. Taxel k averages the stress over its disc:
   r_k(t) = sum_u W_ku p(u, t) A_u.
4. Output. counts_k(t) = clip(round(o_k + g_k r_k(t) + noise), 0, 255) with a
   per-taxel gain g_k and offset o_k, sample noise, jerk spikes.

Randomness comes at three levels, each a documented parameter: the sensor (fixed
per physical fingertip, `sensor_seed`), the collection run (object placement,
tap-depth zero and sensor drift, drawn once per run seed), and the tap (robot
repeatability in x-y and z, sample noise, jerks).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from tactcli.sensor import contact, fingertip
from tactcli.shapes.outline import Outline

SAMPLE_RATE_HZ = 50.0
N_SAMPLES = 100
OUTPUT_MAX = 255


@dataclass(frozen=True)
class SimConfig:
    """Every parameter of the tap simulator; `profiles.py` names the calibrated sets."""

    # Which transduction: "contact" (the physical model below) or "ideal" (each taxel a
    # sigmoid of the edge's signed distance under it: the bound on a tap's evidence)
    model: str = "contact"
    profile: str = "custom"  # the named profile these values came from (recorded)
    # Geometry and pose
    pitch_deg: float = 0.0  # fingertip axis tilt; 0 = pad facing the object
    roll_deg: float = 0.0  # pad roll about the fingertip axis
    centre_mm: tuple[float, float] = (-12.0, 0.0)  # fingertip-frame (x, z) of position 0
    surface_spacing_mm: float = 0.4  # skin sampling for the contact computation
    # Tap time course (2 s at 50 Hz)
    n_samples: int = N_SAMPLES
    sample_rate_hz: float = SAMPLE_RATE_HZ
    descend_s: float = 0.1  # before contact
    press_s: float = 0.2  # ramp down to full depth
    hold_s: float = 1.4
    release_s: float = 0.2
    press_depth_mm: float = 2.0  # nominal indentation of the pad's lowest point
    # "depth": every tap goes to press_depth_mm. "force": the z axis stops when the load
    # reaches that of a flat full-contact press to press_depth_mm (the paper's pressure
    # feedback, Sec. 3.2), so a partial contact presses deeper, up to max_depth_mm.
    press_control: str = "depth"
    max_depth_mm: float = 5.0
    # Mechanics
    stiffness_counts_per_mm: float = 70.0  # E: output counts per mm of indentation
    edge_gain: float = 1.5  # kappa: extra pressure at the edge line
    edge_length_mm: float = 0.6  # lambda: how far the edge concentration reaches
    dielectric_mm: float = fingertip.DIELECTRIC_MM  # T in the Boussinesq kernel
    skin_share: float = 0.0  # beta: share of load the outer skin spreads as a membrane
    skin_spread_mm: float = 2.5  # sigma of the membrane's Gaussian spreading
    taxel_diameter_mm: float = fingertip.TAXEL_DIAMETER_MM
    # Sensor (fixed for one physical fingertip)
    sensor_seed: int = 0
    gain_spread: float = 0.10  # relative sd of per-taxel gain
    offset_counts: float = 3.0  # mean no-load output
    offset_spread_counts: float = 1.5
    sample_noise_counts: float = 1.2  # sd of each sample's noise
    # Tap-to-tap (robot repeatability)
    xy_repeatability_mm: float = 0.02
    z_repeatability_mm: float = 0.03
    jerk_probability: float = 0.03  # per tap, mechanical jerk of the z-axis gears
    jerk_counts: float = 25.0
    # Run-to-run (differences between two collection runs)
    run_object_offset_mm: float = 0.02  # object placement / robot zero, sd per axis
    run_depth_offset_mm: float = 0.02  # z zero of the tapping axis
    run_gain_drift: float = 0.01  # relative sd of per-taxel gain drift
    run_offset_drift_counts: float = 0.3
    #: The largest count a taxel reports: 8 bits (255), or the MTB's no-load level (240)
    #: for a skin read over CAN, where out = NOLOAD - raw saturates at 0 (icub-hardware.md)
    output_max_counts: float = float(OUTPUT_MAX)
    run_yaw_deg: float = 0.0  # sd of the fingertip's yaw on its mount, drawn once per run
    yaw_repeatability_deg: float = 0.0  # sd of its yaw tap to tap (play in the z mechanism)
    # The ideal fingertip ("model = ideal")
    ideal_scale_mm: float = 1.0  # s of each taxel's logistic 1 / (1 + exp(sd / s))
    ideal_amplitude_counts: float = 100.0  # a taxel fully over the object

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class RunEffects:
    """What differs between two collection runs, drawn once from the run's seed."""

    object_offset_mm: tuple[float, float] = (0.0, 0.0)
    depth_offset_mm: float = 0.0
    gain: np.ndarray = field(default_factory=lambda: np.ones(fingertip.N_TAXELS))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(fingertip.N_TAXELS))
    yaw_deg: float = 0.0

    def to_dict(self) -> dict[str, object]:
        return {
            "object_offset_mm": list(self.object_offset_mm),
            "depth_offset_mm": self.depth_offset_mm,
            "gain": self.gain.tolist(),
            "offset": self.offset.tolist(),
            "yaw_deg": self.yaw_deg,
        }


def place(
    xy: np.ndarray, local: np.ndarray, offset: np.ndarray, yaw_deg: np.ndarray | None
) -> np.ndarray:
    """Object-frame x-y (n, G, 2) of fingertip-fixed points `local` (G, 2) for taps at xy
    (n, 2) on an object moved by `offset`, the fingertip turned by yaw_deg (n,) about
    position 0 (None: not turned)."""
    if yaw_deg is None:
        return np.asarray(xy[:, None, :] + local[None] - offset)
    w = np.radians(yaw_deg)[:, None]
    c, s = np.cos(w), np.sin(w)
    x, y = local[None, :, 0], local[None, :, 1]
    turned = np.stack([c * x - s * y, s * x + c * y], axis=-1)
    return np.asarray(xy[:, None, :] + turned - offset)


def press_profile(cfg: SimConfig) -> np.ndarray:
    """Fraction of the full press depth at each sample: descend, press, hold, release."""
    t = np.arange(cfg.n_samples) / cfg.sample_rate_hz
    t1 = cfg.descend_s
    t2 = t1 + cfg.press_s
    t3 = t2 + cfg.hold_s
    t4 = t3 + cfg.release_s
    s = np.zeros_like(t)
    ramp = (t >= t1) & (t < t2)
    s[ramp] = 0.5 - 0.5 * np.cos(np.pi * (t[ramp] - t1) / cfg.press_s)
    s[(t >= t2) & (t < t3)] = 1.0
    rel = (t >= t3) & (t < t4)
    s[rel] = 0.5 + 0.5 * np.cos(np.pi * (t[rel] - t3) / cfg.release_s)
    return s


def _disc_points(radius: float) -> np.ndarray:
    """Unit-area quadrature points of a disc in its own plane (n, 2)."""
    pts = [np.zeros((1, 2))]
    for ring, n in ((0.35, 6), (0.65, 12), (0.9, 18)):
        a = 2 * np.pi * (np.arange(n) + 0.5 * (n % 12 == 0)) / n
        pts.append(ring * radius * np.column_stack([np.cos(a), np.sin(a)]))
    return np.vstack(pts)


class TapSimulator:
    """Simulates taps of the fingertip at given world positions against an outline.

    The sensor's fixed properties (gain, offset) and the skin-to-taxel weights are
    computed once; `simulate` is vectorised over taps.
    """

    def __init__(self, cfg: SimConfig | None = None) -> None:
        self.cfg = cfg or SimConfig()
        c = self.cfg
        self._init_sensor()
        rot = fingertip.pad_down_rotation(c.pitch_deg, c.roll_deg)
        pts, _nrm, area = fingertip.outer_surface(c.surface_spacing_mm)
        world = pts @ rot.T
        z = world[:, 2]
        h = z - z.min()
        if c.press_control not in ("depth", "force"):
            raise ValueError(f"press_control {c.press_control!r} is not 'depth' or 'force'")
        deepest = max(c.press_depth_mm, c.max_depth_mm if c.press_control == "force" else 0.0)
        reach = deepest + 6 * c.z_repeatability_mm + 4 * c.run_depth_offset_mm + 0.5
        keep = h < reach
        centre = np.array([c.centre_mm[0], 0.0, c.centre_mm[1]]) @ rot.T
        #: Skin points that can touch: x-y offsets from position 0 (G, 2) and heights (G,)
        self.footprint = world[keep, :2] - centre[:2]
        self.height = h[keep]
        self.area = area[keep]
        self._height_order = np.argsort(self.height)  # force_depth's breakpoints, per tap
        self.weights = self._taxel_weights(world[keep], rot)  # (G, K)
        # The force of a flat full-contact press to the nominal depth: the force target.
        flat_load = np.maximum(c.press_depth_mm - self.height, 0.0) * self.area
        self.target_force = float(flat_load.sum())

    def _init_sensor(self) -> None:
        """The press time course and one physical fingertip's taxel gains and offsets."""
        c = self.cfg
        self.profile = press_profile(c)
        self.active_samples = np.flatnonzero(self.profile > 0)
        rng = np.random.default_rng([c.sensor_seed, 7])
        k = fingertip.N_TAXELS
        self.gain = np.clip(1.0 + c.gain_spread * rng.standard_normal(k), 0.5, 1.5)
        self.offset = np.clip(
            c.offset_counts + c.offset_spread_counts * rng.standard_normal(k), 0.0, 20.0
        )

    def _taxel_weights(self, skin_world: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """W (G, K): stress on each taxel disc per unit surface pressure, eq. step 3."""
        c = self.cfg
        t = c.dielectric_mm
        disc = _disc_points(0.5 * c.taxel_diameter_mm)
        normals = fingertip.TAXEL_NORMALS / np.linalg.norm(
            fingertip.TAXEL_NORMALS, axis=1, keepdims=True
        )
        w = np.zeros((len(skin_world), fingertip.N_TAXELS))
        for k in range(fingertip.N_TAXELS):
            n = normals[k]
            e1 = np.cross(n, [1.0, 0.0, 0.0])
            if np.linalg.norm(e1) < 1e-6:
                e1 = np.cross(n, [0.0, 1.0, 0.0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(n, e1)
            on_pcb = fingertip.TAXEL_POSITIONS_MM[k] + disc[:, :1] * e1 + disc[:, 1:] * e2
            pcb_world = on_pcb @ rot.T
            d = np.linalg.norm(skin_world[:, None, :] - pcb_world[None, :, :], axis=2)
            d = np.maximum(d, 0.5 * t)
            kernel = 3.0 * t**3 / (2.0 * np.pi * d**5)
            if c.skin_share > 0:
                sig = c.skin_spread_mm
                membrane = np.exp(-0.5 * (d / sig) ** 2) / (2.0 * np.pi * sig**2)
                kernel = (1.0 - c.skin_share) * kernel + c.skin_share * membrane
            w[:, k] = kernel.mean(axis=1) * self.area
        return w

    def run_effects(self, seed: int) -> RunEffects:
        """The run-to-run differences for the collection run with this seed."""
        c = self.cfg
        rng = np.random.default_rng([seed, 1])
        k = fingertip.N_TAXELS
        off = c.run_object_offset_mm * rng.standard_normal(2)
        return RunEffects(  # drawn in this order; the yaw last, so the others never move
            object_offset_mm=(float(off[0]), float(off[1])),
            depth_offset_mm=float(c.run_depth_offset_mm * rng.standard_normal()),
            gain=1.0 + c.run_gain_drift * rng.standard_normal(k),
            offset=c.run_offset_drift_counts * rng.standard_normal(k),
            yaw_deg=float(c.run_yaw_deg * rng.standard_normal()),
        )

    def pressure(
        self,
        outline: Outline,
        xy: np.ndarray,
        depth_mm: np.ndarray,
        run: RunEffects,
        yaw_deg: np.ndarray | None = None,
    ) -> np.ndarray:
        """Noise-free taxel stress (n, n_samples, K) in counts for taps at xy (n, 2)."""
        load, inside = self.loads(outline, xy, run, yaw_deg)
        depth_mm = self.reached_depth(load, inside, depth_mm)
        return np.asarray(self.stress(load, inside, depth_mm) * self.cfg.stiffness_counts_per_mm)

    def stress(self, load: np.ndarray, inside: np.ndarray, depth_mm: np.ndarray) -> np.ndarray:
        """Step 4's stress per unit stiffness (n, n_samples, K) of taps whose skin points
        carry `load` (n, G) pressed to `depth_mm` (n,) (compiled: `contact.taxel_stress`)."""
        return np.asarray(
            contact.taxel_stress(
                load,
                np.ascontiguousarray(depth_mm, dtype=np.float64),
                self._height_order,
                self.height,
                self.weights,
                self.profile[self.active_samples],
                self.active_samples,
                self.cfg.n_samples,
            )
        )

    def reached_depth(
        self, load: np.ndarray, inside: np.ndarray, depth_mm: np.ndarray
    ) -> np.ndarray:
        """The depth (n,) each tap reaches: the commanded one, or under force control that
        less the nominal press plus the depth its load reaches the force target at."""
        c = self.cfg
        if c.press_control != "force":
            return depth_mm
        return np.asarray(
            np.maximum(depth_mm + self.force_depth(load, inside) - c.press_depth_mm, 0.0)
        )

    def loads(
        self, outline: Outline, xy: np.ndarray, run: RunEffects, yaw_deg: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Each footprint point's surface load per mm of indentation (n, G), step 2, and
        whether it lies over the object."""
        c = self.cfg
        sd = self.signed_distances(outline, xy, run, yaw_deg)
        return contact.loads(sd, c.edge_gain, c.edge_length_mm), sd < 0.0

    def signed_distances(
        self, outline: Outline, xy: np.ndarray, run: RunEffects, yaw_deg: np.ndarray | None
    ) -> np.ndarray:
        """Signed distance (n, G) of each footprint point from the outline, for taps at xy."""
        off = np.asarray(run.object_offset_mm, dtype=np.float64)
        if yaw_deg is None:
            pts = np.asarray(xy[:, None, :] + self.footprint[None] - off)
        else:
            w = np.radians(yaw_deg)
            pts = contact.place(xy, self.footprint, off, np.cos(w), np.sin(w))
        return np.asarray(outline.signed_distance(pts))

    def force_depth(self, load: np.ndarray, inside: np.ndarray) -> np.ndarray:
        """Depth (n,) at which each tap's load reaches the flat press's force, capped at
        `max_depth_mm` (compiled: `contact.force_depths`)."""
        return np.asarray(
            contact.force_depths(
                np.ascontiguousarray(load, dtype=np.float64),
                np.ascontiguousarray(inside),
                self._height_order,
                self.height,
                self.area,
                self.target_force,
                self.cfg.max_depth_mm,
            )
        )

    def held_reading(
        self, outline: Outline, xy: np.ndarray, depth_mm: float, run: RunEffects
    ) -> np.ndarray:
        """The noise-free reading (K,) uint8 of the finger held at `depth_mm` over xy (2,):
        what the skin reads at that depth on the way down (no jitter, noise or jerks, and
        no draws, so the taps' own streams never move)."""
        c = self.cfg
        yaw = None if run.yaw_deg == 0.0 else np.array([run.yaw_deg])
        depth = np.array([max(depth_mm + run.depth_offset_mm, 0.0)])
        stress = self.pressure(outline, np.asarray(xy, dtype=np.float64)[None], depth, run, yaw)
        hold = stress[:, int(np.argmax(self.profile)), None, :]  # (1, 1, K): the full press
        base, scale = self.offset + run.offset, self.gain * run.gain
        counts = contact.readings(hold, base, scale, np.zeros_like(hold), 0.0)
        top = min(float(OUTPUT_MAX), c.output_max_counts)
        return np.asarray(contact.quantise(counts, top)[0, 0])

    def simulate(
        self,
        outline: Outline,
        xy: np.ndarray,
        rngs: Sequence[np.random.Generator] | np.random.Generator,
        run: RunEffects,
    ) -> np.ndarray:
        """Taps (n, n_samples, K) uint8 at commanded positions xy (n, 2).

        `rngs` gives each tap its own generator (a single one is used for every tap in
        turn), so a tap depends only on its own key: a rig that taps one pose at a time
        reproduces a batched run exactly. `run` holds the run-to-run effects.
        """
        c = self.cfg
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        n = len(xy)
        k = fingertip.N_TAXELS
        gens = [rngs] * n if isinstance(rngs, np.random.Generator) else list(rngs)
        if len(gens) != n:
            raise ValueError(f"{len(gens)} generators for {n} taps")
        jitter = np.empty((n, 2))
        depth_noise = np.empty(n)
        noise = np.empty((n, c.n_samples, k))
        jerks: list[tuple[int, int, np.ndarray, float]] = []
        yaw_noise = np.zeros(n)
        for i, g in enumerate(gens):  # each tap's draws, in a fixed order
            jitter[i] = g.standard_normal(2)
            depth_noise[i] = g.standard_normal()
            noise[i] = g.standard_normal((c.n_samples, k))
            if g.random() < c.jerk_probability:
                start = int(g.integers(0, c.n_samples - 3))
                taxels = g.choice(k, size=int(g.integers(1, 5)), replace=False)
                jerks.append((i, start, taxels, c.jerk_counts * g.uniform(0.5, 1.0)))
            if c.yaw_repeatability_deg > 0:  # drawn last, so the draws above never move
                yaw_noise[i] = g.standard_normal()
        actual = xy + c.xy_repeatability_mm * jitter
        depth = c.press_depth_mm + run.depth_offset_mm + c.z_repeatability_mm * depth_noise
        yaw = None
        if run.yaw_deg != 0.0 or c.yaw_repeatability_deg > 0:
            yaw = run.yaw_deg + c.yaw_repeatability_deg * yaw_noise
        stress = self.pressure(outline, actual, np.maximum(depth, 0.0), run, yaw)
        base, scale = self.offset + run.offset, self.gain * run.gain
        counts = contact.readings(stress, base, scale, noise, float(c.sample_noise_counts))
        for i, start, taxels, amp in jerks:
            counts[i, start : start + 3, taxels] += amp * np.array([1.0, 0.6, 0.3])[None, :]
        top = min(float(OUTPUT_MAX), c.output_max_counts)
        return np.asarray(contact.quantise(counts, top))


class IdealTapSimulator(TapSimulator):
    """The ideal fingertip: each taxel, at its FTX2 position projected on the pad, reads
    a sigmoid of the edge's signed distance under it (1 over the object, 0 off it).

    Not a model of the iCub fingertip but the bound on what one tap of any 12-taxel
    fingertip could tell (as `--forward oracle` is for forward models): every taxel is
    modulated by the edge, with little noise. Position 0 is the taxels' centroid. Noise,
    run effects and the draw order are the contact model's.
    """

    def __init__(self, cfg: SimConfig | None = None) -> None:
        self.cfg = cfg or SimConfig(model="ideal")
        self._init_sensor()
        c = self.cfg
        rot = fingertip.pad_down_rotation(c.pitch_deg, c.roll_deg)
        world = fingertip.TAXEL_POSITIONS_MM @ rot.T
        #: The footprint is the taxels themselves: each one's x-y offset from position 0 (K, 2)
        self.footprint = world[:, :2] - world[:, :2].mean(axis=0)

    def pressure(
        self,
        outline: Outline,
        xy: np.ndarray,
        depth_mm: np.ndarray,
        run: RunEffects,
        yaw_deg: np.ndarray | None = None,
    ) -> np.ndarray:
        """Taxel responses (n, n_samples, K) in counts: amplitude x sigmoid x press profile,
        scaled by the depth reached against the nominal depth."""
        c = self.cfg
        sd = self.signed_distances(outline, xy, run, yaw_deg)  # (n, K)
        r = 0.5 * (1.0 - np.tanh(0.5 * sd / c.ideal_scale_mm))  # 1 / (1 + exp(sd / s))
        depth = depth_mm / c.press_depth_mm if c.press_depth_mm > 0 else np.ones(len(xy))
        return np.asarray(
            c.ideal_amplitude_counts
            * (r * depth[:, None])[:, None, :]
            * self.profile[None, :, None]
        )
