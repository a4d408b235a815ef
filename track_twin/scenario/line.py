"""A line as a list of sections: many settlement predictions along one chainage.

A line (hundreds of km) is far longer than the track model (about 100 m).  It is predicted
as a list of **sections**, each one an ordinary prediction
(:func:`track_twin.scenario.prediction.build_prediction`) over a window of the line:

* every section *keeps* its results over ``[keep_from_m, keep_to_m]`` of the chainage; the kept
  ranges of a line are ordered and do not overlap;
* its wheels run over ``[keep_from_m - overlap_m, keep_to_m + tail_m]`` (the window of
  :func:`track_twin.field.section.measured_section`), so that the window's ends lie outside what
  is kept.  The two are not alike: the response is causal, so the **lead-in** ``overlap_m``
  must outlast the wake of the vehicle's start (its slowest mode, which decays over
  :func:`wake_length_m`, 46 m for the default vehicle at 100 m/s), while the **tail**
  ``tail_m`` needs only the vehicle's wheel span and the rail's bending reach (a few
  characteristic lengths, under 1 m each);
* every section runs to the same load-cycle count, ``prediction.n_max``, on the same fixed
  ΔN: ``prediction.y_max`` does not stop a section (each window would stop when its own worst
  sleeper, often one in its lead-in, reached it: sections at different N), and an adaptive ΔN
  is refused (each window would choose its own);
* the model keeps the configured margins before and after the wheel run
  (``passage.start_x_m`` and ``track.length_m - passage.end_x_m``).

Sections come from a survey or ``x_m,level_m`` profile longer than the model
(:func:`sections_from_profile`: the line is what the profile covers less the margins, cut in
sections of ``section_m``) or from a line config listing them (:func:`load_line`: chainage
range and overrides of ``track``, ``prediction``, ``settlement``... per section).

Each section is a pure function of its :class:`SectionSpec` (config, window, seed):
:func:`run_section` returns plain arrays, and its seed comes from the line seed and the
section's chainage (:func:`section_seed`), so a line's results do not depend on how its
sections are shared among workers.  Pure of ROS; numpy/scipy and the scenario layer only.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..core.errors import ConfigError, InputError
from ..core.profile import read_profile_csv
from .config import load_config, load_yaml_file, section, section_class

__all__ = [
    "LineSpec", "SectionSpec", "load_line", "profile_extent_m", "run_section", "section_seed",
    "sections_from_profile", "wake_length_m",
]

#: config sections a line section may override
SECTION_OVERRIDES = ("track", "integration", "vehicle", "contact", "passage", "irregularity", "quality",
                     "settlement", "prediction")
#: default lead-in (m of wheel run before what is kept): 2.2 wake lengths of the default
#: vehicle (46 m, :func:`wake_length_m`), where its start transient is down to e^-2.2 = 11 %
DEFAULT_OVERLAP_M = 100.0
#: default tail (m of wheel run after what is kept): wheel span + rail bending reach, with room
DEFAULT_TAIL_M = 20.0
#: y_max given to every section: the largest the config accepts, so that it never stops one
_NO_Y_MAX_M = 1.0


def section_seed(line_seed: int, chainage_m: float) -> int:
    """Seed of the section starting at ``chainage_m`` (m) on a line of seed ``line_seed``.

    ``numpy.random.SeedSequence`` with the line seed and the chainage in whole mm as entropy:
    the same section gets the same seed however the line is split among workers, and two
    sections of one line get independent streams.
    """
    mm = int(round(float(chainage_m) * 1000.0))
    if mm < 0:
        raise ConfigError(f"chainage {chainage_m:g} m is negative")
    ss = np.random.SeedSequence([int(line_seed), mm])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class SectionSpec:
    """One section of a line: everything :func:`run_section` needs, and nothing else.

    Attributes
    ----------
    index : position in the line (0 first)
    keep_from_m, keep_to_m : chainage whose results are kept, m
    run_from_m, run_to_m : chainage the wheels run over, m (contains the kept range)
    config : the section's config (the line's base with the section's overrides)
    seed : irregularity seed (used when no measured profile is given)
    profile : measured profile file (survey or x_m,level_m CSV on the chainage), or None
    """

    index: int
    keep_from_m: float
    keep_to_m: float
    run_from_m: float
    run_to_m: float
    config: Mapping[str, Any] = field(repr=False)
    seed: int = 0
    profile: str | None = None
    rail: str = "mean"
    max_gap_m: float = 0.0

    @property
    def key(self) -> str:
        """File-name key: the kept range (mm) and a hash of every input, so a finished result
        is reused only by a rerun of the very same section."""
        body = json.dumps({
            "keep": [self.keep_from_m, self.keep_to_m], "run": [self.run_from_m, self.run_to_m],
            "config": self.config, "seed": self.seed, "profile": self.profile, "rail": self.rail,
            "max_gap_m": self.max_gap_m,
            "profile_stat": _stat(self.profile),
            # what run_section does with them: 2 = every section to N = n_max, y_max no stop
            "scheme": 2,
        }, sort_keys=True, default=str)
        h = hashlib.sha256(body.encode()).hexdigest()[:12]
        return f"{int(round(self.keep_from_m * 1000)):012d}-{int(round(self.keep_to_m * 1000)):012d}-{h}"

    @property
    def label(self) -> str:
        return f"section {self.index} (km {self.keep_from_m / 1000:.3f}-{self.keep_to_m / 1000:.3f})"


def _stat(path: str | None):
    if path is None:
        return None
    try:
        st = Path(path).stat()
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


@dataclass(frozen=True)
class LineSpec:
    """A line: its name, track, seed, segment length and sections (ordered, not overlapping)."""

    name: str
    track: str
    seed: int
    sections: tuple[SectionSpec, ...]
    segment_m: float = 200.0

    @property
    def from_m(self) -> float:
        return self.sections[0].keep_from_m

    @property
    def to_m(self) -> float:
        return self.sections[-1].keep_to_m


def _margins_m(config: Mapping[str, Any]) -> tuple[float, float]:
    """Model margins before and after the wheel run, m (from the config's passage and track)."""
    track = section(config, "track")
    passage = section(config, "passage")
    return float(passage.start_x_m), max(float(track.length_m) - float(passage.end_x_m), 0.0)


def profile_extent_m(path: str, rail: str = "mean", max_gap_m: float = 0.0) -> tuple[float, float]:
    """Chainage covered by a survey or ``x_m,level_m`` profile, m."""
    from ..field.section import is_survey_csv
    from ..field.survey import read_survey_csv

    if is_survey_csv(path):
        s = read_survey_csv(path)
        return float(s.start_m), float(s.end_m)
    prof, _ = read_profile_csv(path, max_gap_m=max_gap_m)
    return float(prof.x_m[0]), float(prof.x_m[-1])


def _check_schedule(config: Mapping[str, Any], where: str) -> None:
    """Refuse what would give the sections of one line different cycle schedules."""
    if section(config, "prediction").adaptive:
        raise ConfigError(f"{where}: `prediction.adaptive` must be false on a line: each section would choose "
                          "its own ΔN, and sections must share one cycle schedule (fixed delta_cycles)")


def wake_length_m(config: Mapping[str, Any] | None = None) -> float:
    """Distance over which the start transient of a passage decays by e, m.

    A window's wheels start from a static pose, whereas in a longer model the same vehicle
    arrives there moving, with the response the irregularity behind it left.  The difference is
    a free vibration of the vehicle, which decays as ``exp(-sigma t)`` in its slowest mode, so
    over ``v / sigma`` metres at speed ``v``.  The modes are those of the vehicle's ``M``,
    ``C``, ``K`` with each wheel on the track's static point stiffness (Winkler beam,
    ``8 EI beta^3`` with ``beta = (k / 4 EI)^(1/4)``, ``k`` the support stiffness per metre)
    in series with the linearised Hertz spring; a vehicle without DOFs (moving force) leaves
    only the track's own transient, given here as the beam's characteristic length ``1 / beta``.
    """
    from scipy.linalg import eigvals

    from .assemble import build_scenario

    sc = build_scenario(dict(config or {}))
    track, veh = sc.track, sc.vehicle
    tc = track.config
    ei = tc.youngs_modulus_pa * tc.second_moment_m4
    k = tc.support_stiffness_n_per_m / tc.sleeper_spacing_m
    beta = (k / (4.0 * ei)) ** 0.25
    nv = 0 if veh is None else np.asarray(veh.M).shape[0]
    if nv == 0:
        return float(1.0 / beta)
    k_track = 8.0 * ei * beta**3
    fs = np.asarray(veh.static_wheel_loads_n, dtype=float)
    ch = float(sc.hertz_coefficient)
    # linearised Hertz stiffness at the static load: dF/d(delta) = 1.5 CH^(2/3) F^(1/3)
    k_h = 1.5 * ch ** (2.0 / 3.0) * np.cbrt(fs)
    kw = 1.0 / (1.0 / k_track + 1.0 / k_h)
    K = np.array(veh.K, dtype=float)
    for j, dof in enumerate(veh.wheel_dofs):
        K[dof, dof] += kw[j]
    M, C = np.asarray(veh.M, dtype=float), np.asarray(veh.C, dtype=float)
    A = np.block([[np.zeros((nv, nv)), np.eye(nv)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    sigma = float(np.min(-eigvals(A).real))
    return float(sc.passage.speed_m_s / sigma)


def _check_sections(sections: list[SectionSpec], where: str) -> None:
    if not sections:
        raise ConfigError(f"{where}: no sections")
    for a, b in zip(sections, sections[1:]):
        if b.keep_from_m < a.keep_from_m:
            raise ConfigError(f"{where}: sections are not in chainage order ({b.label} after {a.label})")
        if b.keep_from_m < a.keep_to_m - 1e-9:
            raise ConfigError(f"{where}: {a.label} and {b.label} overlap")


def _run_from_m(keep_from_m: float, overlap_m: float, config: Mapping[str, Any], grid_m: float) -> float:
    """Start of the wheel run: ``overlap_m`` before the kept range or a little more, so that the
    window's model starts on the line's sleeper grid (``grid_m`` + whole bays).  Sections then
    put their sleepers at the same chainages, as one long model would: otherwise two windows
    would sample the profile at sleepers up to half a bay apart."""
    lead, _ = _margins_m(config)
    a = float(section(config, "track").sleeper_spacing_m)
    bays = math.floor((keep_from_m - overlap_m - lead - grid_m) / a + 1e-9)
    return round(grid_m + bays * a + lead, 6)


def _check_covered(sections: list[SectionSpec], path: str, rail: str, max_gap_m: float,
                   config: Mapping[str, Any]) -> None:
    """Refuse a profile that does not cover every section with its wheel run and margins."""
    c0, c1 = profile_extent_m(path, rail, max_gap_m)
    lead, tail = _margins_m(config)
    need0 = sections[0].run_from_m - lead
    need1 = sections[-1].run_to_m + tail
    if need0 < c0 - 1e-6 or need1 > c1 + 1e-6:
        raise InputError(
            f"{path} covers km {c0 / 1000:.3f}-{c1 / 1000:.3f}; the line's sections need km "
            f"{need0 / 1000:.3f}-{need1 / 1000:.3f} (kept km {sections[0].keep_from_m / 1000:.3f}-"
            f"{sections[-1].keep_to_m / 1000:.3f}, {lead:g} m of model and the overlap before it, "
            f"{tail:g} m after)"
        )


def sections_from_profile(
    path: str,
    config: Mapping[str, Any] | None = None,
    *,
    section_m: float = 100.0,
    overlap_m: float = DEFAULT_OVERLAP_M,
    tail_m: float = DEFAULT_TAIL_M,
    seed: int = 0,
    rail: str = "mean",
    max_gap_m: float = 0.0,
    name: str = "line",
    track: str = "1",
) -> LineSpec:
    """Cut a profile longer than the model into sections of ``section_m`` kept metres.

    The line is what the profile covers less, at its start, the model's margin and the
    lead-in ``overlap_m`` (wheel run before each kept range, m) and, at its end, the tail
    ``tail_m`` (wheel run after it, m) and the margin; the last section is shorter when the
    line is not a whole number of sections.

    Raises
    ------
    InputError
        A profile too short for one section with its margins.
    """
    config = dict(config or {})
    if not section_m > 0 or not overlap_m >= 0 or not tail_m >= 0:
        raise ConfigError(f"section length must be > 0 and overlap, tail >= 0 m, got {section_m:g}, "
                          f"{overlap_m:g}, {tail_m:g}")
    _check_schedule(config, f"config of {path}")
    c0, c1 = profile_extent_m(path, rail, max_gap_m)
    lead, tail = _margins_m(config)
    a, b = c0 + lead + overlap_m, c1 - tail - tail_m
    if b - a < 1.0:
        raise InputError(
            f"{path} covers {c1 - c0:.1f} m: too short for one section ({lead:g} m + {overlap_m:g} m before "
            f"and {tail_m:g} m + {tail:g} m after what is kept)"
        )
    n = int(math.ceil((b - a) / section_m - 1e-9))
    # the section bounds in whole mm, so that the seeds and file keys are exact
    edges = [round(a + k * section_m, 3) for k in range(n)] + [round(b, 3)]
    out = []
    for i, (k0, k1) in enumerate(zip(edges, edges[1:])):
        # the first window's model starts at the profile's start: the line's sleeper grid
        out.append(SectionSpec(i, k0, k1, _run_from_m(k0, overlap_m, config, c0), k1 + tail_m, config,
                               section_seed(seed, k0), str(path), rail, max_gap_m))
    return LineSpec(name, track, int(seed), tuple(out), float(section(config, "quality").segment_length))


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict:
    out = copy.deepcopy(dict(base))
    for name, body in over.items():
        out[name] = {**(out.get(name) or {}), **(body or {})}
    return out


def load_line(path: str | Path) -> LineSpec:
    """Read a line config.

    The file is a mapping::

        line: {name: LGV, track: "1", seed: 7, overlap_m: 100, tail_m: 20, profile: survey.csv, rail: mean}
        config: {track: {...}, prediction: {...}, ...}   # every section's base (or a file name)
        sections:
          - {from_km: 12.000, to_km: 12.060}
          - {from_km: 12.060, to_km: 12.120, settlement: {...}, prediction: {...}}

    Each section's overrides are merged key by key into the base; every section's config is
    validated before any work starts.  ``overlap_m`` (default :data:`DEFAULT_OVERLAP_M`) and
    ``tail_m`` (default :data:`DEFAULT_TAIL_M`) are the wheel run before and after each kept
    range.  Without ``line.profile`` each section's profile is generated from the
    ``irregularity`` section with the section's own seed.

    Raises
    ------
    ConfigError
        Unknown keys, overlapping or unordered sections, an invalid section config, an
        adaptive ΔN.
    InputError
        A profile that does not cover the sections.
    """
    p = Path(path)
    data = load_yaml_file(p, "line config")
    if not isinstance(data, dict) or not isinstance(data.get("sections"), list):
        raise ConfigError(f"line config {p} must be a mapping with a `sections` list")
    unknown = set(data) - {"line", "config", "sections"}
    if unknown:
        raise ConfigError(f"line config {p}: unknown key `{sorted(unknown)[0]}` (known: line, config, sections)")
    head = data.get("line") or {}
    if not isinstance(head, dict):
        raise ConfigError(f"line config {p}: `line` must be a mapping")
    known = {"name", "track", "seed", "overlap_m", "tail_m", "profile", "rail", "max_gap_m"}
    bad = set(head) - known
    if bad:
        raise ConfigError(f"line config {p}: unknown key `line.{sorted(bad)[0]}` (known: {', '.join(sorted(known))})")
    base = data.get("config") or {}
    if isinstance(base, str):
        base = load_config((p.parent / base) if not Path(base).is_absolute() else base)
    if not isinstance(base, dict):
        raise ConfigError(f"line config {p}: `config` must be a mapping of sections or a config file name")
    for name, body in base.items():
        section_class(name).from_mapping(body)
    try:
        seed = int(head.get("seed", 0))
        overlap = float(head.get("overlap_m", DEFAULT_OVERLAP_M))
        tail_run = float(head.get("tail_m", DEFAULT_TAIL_M))
        max_gap = float(head.get("max_gap_m", 0.0))
    except (TypeError, ValueError):
        raise ConfigError(f"line config {p}: `line.seed`, `overlap_m`, `tail_m` and `max_gap_m` must be numbers") from None
    if not 0 <= seed <= 2**63 - 1 or not overlap >= 0 or not tail_run >= 0:
        raise ConfigError(f"line config {p}: `line.seed` must be >= 0, `overlap_m` and `tail_m` >= 0")
    profile = head.get("profile")
    if profile is not None:
        profile = str(p.parent / profile) if not Path(profile).is_absolute() else str(profile)
    rail = str(head.get("rail", "mean"))
    grid = profile_extent_m(profile, rail, max_gap)[0] if profile is not None else 0.0
    out: list[SectionSpec] = []
    for i, s in enumerate(data["sections"]):
        where = f"line config {p}: section {i}"
        if not isinstance(s, dict) or "from_km" not in s or "to_km" not in s:
            raise ConfigError(f"{where} must be a mapping with `from_km` and `to_km`")
        extra = set(s) - {"from_km", "to_km", *SECTION_OVERRIDES}
        if extra:
            raise ConfigError(f"{where}: unknown key `{sorted(extra)[0]}` (overrides: {', '.join(SECTION_OVERRIDES)})")
        try:
            k0, k1 = round(float(s["from_km"]) * 1000.0, 3), round(float(s["to_km"]) * 1000.0, 3)
        except (TypeError, ValueError):
            raise ConfigError(f"{where}: `from_km` and `to_km` must be numbers") from None
        if not k1 > k0 or k0 < 0:
            raise ConfigError(f"{where}: `to_km` ({k1 / 1000:g}) must be beyond `from_km` ({k0 / 1000:g}) >= 0")
        cfg = _merge(base, {k: v for k, v in s.items() if k in SECTION_OVERRIDES})
        for name, body in cfg.items():
            if body is not None and not isinstance(body, dict):
                raise ConfigError(f"{where}: `{name}` must be a mapping")
            try:
                section_class(name).from_mapping(body)
            except ConfigError as e:
                raise ConfigError(f"{where}: {e}") from None
        _check_schedule(cfg, where)
        # sleepers on one grid along the line: whole bays from the profile's start (chainage 0
        # without a profile)
        out.append(SectionSpec(i, k0, k1, _run_from_m(k0, overlap, cfg, grid), k1 + tail_run, cfg,
                               section_seed(seed, k0), profile, rail, max_gap))
    _check_sections(out, f"line config {p}")
    if out[0].run_from_m - _margins_m(out[0].config)[0] < 0 and profile is None:
        raise ConfigError(f"line config {p}: the first section's model would start before chainage 0")
    if profile is not None:
        _check_covered(out, profile, rail, max_gap, out[0].config)
        for s in out[1:]:
            _check_covered([s], profile, rail, max_gap, s.config)
    return LineSpec(str(head.get("name", p.stem)), str(head.get("track", "1")), seed, tuple(out),
                    float(section(base, "quality").segment_length))


def _generated_config(spec: SectionSpec) -> tuple[dict, float]:
    """A section without a measured profile: the model fitted to the wheel run, the profile
    generated with the section's seed; returns the config and the chainage of x = 0."""
    cfg = copy.deepcopy(dict(spec.config))
    track = section(cfg, "track")
    lead, tail = _margins_m(cfg)
    bays = int(math.ceil((lead + spec.run_to_m - spec.run_from_m + tail) / track.sleeper_spacing_m - 1e-9))
    length = bays * track.sleeper_spacing_m
    cfg["track"] = {**(cfg.get("track") or {}), "length_m": length}
    cfg["passage"] = {**(cfg.get("passage") or {}), "start_x_m": lead,
                      "end_x_m": lead + spec.run_to_m - spec.run_from_m,
                      "monitor_x_m": [round(lead + 0.5 * (spec.run_to_m - spec.run_from_m), 3)]}
    cfg["irregularity"] = {**(cfg.get("irregularity") or {}), "seed": spec.seed}
    return cfg, spec.run_from_m - lead


def run_section(spec: SectionSpec) -> dict[str, Any]:
    """Predict one section; plain arrays on the line's chainage, over the kept range only.

    Returns
    -------
    dict
        ``sleeper_km`` and ``tau_m`` (final settlement per kept sleeper, m), ``grid_km``,
        ``d1_m`` and ``d2_m`` (D1/D2 of the final level over the kept grid, m),
        ``cycles`` (N per record) and ``d1_hist_m`` (D1 over the kept grid per record, m),
        ``al_m``/``il_m``/``ial_m`` (the D1 limits, m), ``traffic_rate``/``start_date``, ``load_cycles``.
    """
    from ..core.en13848 import band_filter
    from .prediction import build_prediction

    if spec.profile is not None:
        setup = build_prediction(spec.config, irregularity_csv=spec.profile, rail=spec.rail,
                                 max_gap_m=spec.max_gap_m, from_km=spec.run_from_m / 1000.0,
                                 to_km=spec.run_to_m / 1000.0)
        origin = setup.base.section.origin_m
    else:
        cfg, origin = _generated_config(spec)
        setup = build_prediction(cfg)
    # one stop for every section of the line: N = n_max (see the module docstring); the
    # plausibility warning on so large a y_max is for a user's unit mistake, not for this
    from ..core.limits import PlausibilityWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlausibilityWarning)
        setup.config = dataclasses.replace(setup.config, y_max=_NO_Y_MAX_M)
    result = setup.run()
    x = setup.grid_x_m + origin
    q = setup.base.quality
    dx = float(np.mean(np.diff(setup.grid_x_m)))
    eps = 1e-6
    on_grid = (x >= spec.keep_from_m - eps) & (x < spec.keep_to_m - eps)
    sx = setup.sleeper_x_m + origin
    on_sleeper = (sx >= spec.keep_from_m - eps) & (sx < spec.keep_to_m - eps)
    d1_hist = []
    for r in result.records:
        if r.level_m is None:  # pragma: no cover - the loop keeps every level
            raise InputError(f"{spec.label}: the prediction kept no levels")
        d1_hist.append(band_filter(np.asarray(r.level_m, dtype=float), dx, q.d1_band, q.filter_order)[on_grid])
    final = np.asarray(result.records[-1].level_m, dtype=float)
    lim = setup.limits_info()
    cfg = setup.config
    return {
        "index": spec.index, "keep_m": np.array([spec.keep_from_m, spec.keep_to_m]),
        "sleeper_m": sx[on_sleeper], "tau_m": np.asarray(result.records[-1].tau_m)[on_sleeper],
        "grid_m": x[on_grid],
        "d1_m": d1_hist[-1],
        "d2_m": band_filter(final, dx, q.d2_band, q.filter_order)[on_grid],
        "cycles": result.cycles_history, "d1_hist_m": np.array(d1_hist),
        "al_m": float(lim["al_m"]), "il_m": float(lim["il_m"]), "ial_m": float(lim["ial_m"]),
        "load_cycles": float(result.load_cycles),
        "traffic_rate": np.nan if cfg.traffic_rate is None else float(cfg.traffic_rate),
        "start_date": cfg.start_date or "",
        "line_speed_kmh": float(setup.line_speed_kmh),
    }
