"""Scenario files (TOML) validated with pydantic: the only place where input is checked.

Units are SI and carried in field names at this boundary (``crest_elevation_m``). Unknown keys
are errors (``extra="forbid"``) so a typo never silently falls back to a default.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import InputError

Point = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=False)


class Retention(_Strict):
    """Unsaturated behaviour of a zone (used by the variably saturated model)."""

    model: Literal["step", "van_genuchten"] = "step"
    alpha_per_m: float = Field(1.0, gt=0, le=1e3, description="van Genuchten alpha [1/m]")
    n: float = Field(2.0, gt=1.0, le=20.0, description="van Genuchten n [-]")
    residual_water_content: float = Field(0.0, ge=0, lt=1)
    residual_relative_conductivity: float = Field(1e-6, gt=0, lt=1)
    transition_head_m: float = Field(0.05, gt=0, le=100, description="step model: width of the k_r ramp [m]")


class Material(_Strict):
    hydraulic_conductivity_m_per_s: Optional[float] = Field(None, gt=0, le=10.0)
    impervious: bool = False
    anisotropy_ratio: float = Field(1.0, gt=0, le=1e6, description="K_minor / K_major")
    anisotropy_angle_deg: float = Field(0.0, ge=-90, le=90)
    porosity: float = Field(0.3, gt=0, lt=1)
    specific_storage_per_m: float = Field(1e-5, ge=0, le=1.0)
    specific_gravity: float = Field(2.65, gt=1.0, le=5.0)
    retention: Retention = Retention()

    @model_validator(mode="after")
    def _k_or_impervious(self):
        if not self.impervious and self.hydraulic_conductivity_m_per_s is None:
            raise ValueError("hydraulic_conductivity_m_per_s is required unless impervious = true")
        return self


class Zone(_Strict):
    name: str
    material: str
    polygon_m: list[Point] = Field(min_length=3)


class Overlay(_Strict):
    """An extra polygon that multiplies the conductivity of whatever zone it covers
    (a dislocation zone after dynamic loading, a crack band along an interface)."""

    name: str
    polygon_m: list[Point] = Field(min_length=3)
    conductivity_multiplier: float = Field(gt=0, le=1e12)


class Boundary(_Strict):
    """A boundary condition on the exterior edges lying on ``polyline_m``.

    kinds: ``reservoir`` (H = reservoir level below it, no flow above), ``tailwater``
    (H = tailwater level below it, potential seepage face above), ``seepage_face`` and ``drain``
    (potential seepage face: H = z where water exits, no flow elsewhere), ``head`` (H = head_m),
    ``flux`` (inflow flux_m_per_s per unit area, positive into the domain), ``no_flow``.
    Exterior edges on no polyline are no-flow.
    """

    name: str
    kind: Literal["reservoir", "tailwater", "seepage_face", "drain", "head", "flux", "no_flow"]
    polyline_m: list[Point] = Field(min_length=2)
    head_m: Optional[float] = None
    flux_m_per_s: Optional[float] = None

    @model_validator(mode="after")
    def _values(self):
        if self.kind == "head" and self.head_m is None:
            raise ValueError("kind = 'head' needs head_m")
        if self.kind == "flux" and self.flux_m_per_s is None:
            raise ValueError("kind = 'flux' needs flux_m_per_s")
        return self


class Dislocation(_Strict):
    """Band along the core–concrete interface opened by dynamic loading (report Fig. 25)."""

    enabled: bool = True
    thickness_m: float = Field(1.0, gt=0, le=20)
    conductivity_multiplier: float = Field(1e4, gt=0, le=1e12)


class Embankment(_Strict):
    """Parametric zoned embankment on a foundation; x = 0 at the crest centre, z = 0 at ground."""

    crest_elevation_m: float = Field(30.0, gt=0, le=300)
    crest_width_m: float = Field(8.0, gt=0, le=100)
    upstream_slope_h_per_v: float = Field(2.5, ge=1.0, le=10)
    downstream_slope_h_per_v: float = Field(2.0, ge=1.0, le=10)
    core_top_width_m: float = Field(4.0, gt=0, le=50)
    core_side_slope_h_per_v: float = Field(0.3, ge=0, le=2)
    filter_width_m: float = Field(1.5, ge=0, le=20)
    toe_drain_length_m: float = Field(12.0, ge=0, le=200)
    toe_drain_height_m: float = Field(1.0, gt=0, le=20)
    foundation_depth_m: float = Field(10.0, ge=0, le=200)
    foundation_extent_m: float = Field(30.0, ge=0, le=1000, description="beyond each toe")
    concrete_under_core: bool = True
    dislocation: Dislocation = Dislocation()
    core_material: str = "core"
    filter_material: str = "filter"
    shell_material: str = "shell"
    drain_material: str = "drain"
    foundation_material: str = "foundation"
    concrete_material: str = "concrete"


class Hydraulics(_Strict):
    reservoir_level_m: float
    tailwater_level_m: float = 0.0


class MeshSettings(_Strict):
    max_area_m2: float = Field(1.0, gt=0, le=1e6)
    min_angle_deg: float = Field(30.0, ge=10, le=34)


class Adaptivity(_Strict):
    enabled: bool = True
    max_levels: int = Field(3, ge=0, le=12)
    max_nodes: int = Field(60_000, ge=100, le=5_000_000)
    refine_fraction: float = Field(0.3, gt=0, lt=1, description="Dörfler bulk fraction")
    discharge_tolerance: float = Field(0.01, gt=0, le=1)
    phreatic_tolerance_m: float = Field(0.05, gt=0)
    min_area_m2: float = Field(1e-4, gt=0)


class Transient(_Strict):
    enabled: bool = False
    duration_s: float = Field(86400.0, gt=0)
    initial_step_s: float = Field(60.0, gt=0)
    tolerance_m: float = Field(1e-3, gt=0, description="local error per step (step doubling)")
    output_times_s: list[float] = []
    initial_head_m: Optional[float] = None


class SeepageSettings(_Strict):
    model: Literal["sharp", "variably_saturated"] = "sharp"
    residual_relative_conductivity: float = Field(
        1e-4, gt=0, lt=1e-1, description="sharp model: dry conductivity relative to the smallest saturated K")
    surface_transition_elements: float = Field(
        0.0, ge=0, le=2, description="sharp model: k_r ramp width as a multiple of the element's vertical extent")
    surface_transition_fraction: float = Field(
        1e-3, ge=0, le=0.1, description="sharp model: width of the k_r ramp centred on psi = 0, as a fraction of the head range")
    surface_ramp: Literal["smooth", "linear"] = Field(
        "smooth", description="sharp model: C1 sigmoid with exponential dry tail (default) or the flat-sided linear ramp")
    max_iterations: int = Field(60, ge=1, le=1000)
    tolerance: float = Field(1e-9, gt=0, lt=1e-2)
    linear_solver: Literal["direct", "amg"] = "direct"
    sections_x_m: list[float] = []


class SeepageScenario(_Strict):
    title: str = "damcrack seepage scenario"
    materials: dict[str, Material]
    embankment: Optional[Embankment] = None
    zones: Optional[list[Zone]] = None
    overlays: list[Overlay] = []
    boundaries: Optional[list[Boundary]] = None
    hydraulics: Hydraulics
    mesh: MeshSettings = MeshSettings()
    adaptivity: Adaptivity = Adaptivity()
    seepage: SeepageSettings = SeepageSettings()
    transient: Transient = Transient()

    @model_validator(mode="after")
    def _consistency(self):
        if (self.embankment is None) == (self.zones is None):
            raise ValueError("give exactly one of [embankment] (parametric) or [[zones]] (polygons)")
        if self.zones is not None and not self.boundaries:
            raise ValueError("[[zones]] sections need [[boundaries]]")
        used = (
            [z.material for z in self.zones]
            if self.zones is not None
            else _embankment_materials(self.embankment)
        )
        for name in used:
            if name not in self.materials:
                raise ValueError(f"zone material '{name}' is not defined under [materials]")
        if self.embankment is not None:
            crest = self.embankment.crest_elevation_m
            if not (0.0 < self.hydraulics.reservoir_level_m <= crest):
                raise ValueError(
                    f"hydraulics.reservoir_level_m = {self.hydraulics.reservoir_level_m} must lie in "
                    f"(0, crest_elevation_m = {crest}]"
                )
        if self.hydraulics.tailwater_level_m >= self.hydraulics.reservoir_level_m:
            raise ValueError("hydraulics.tailwater_level_m must be below reservoir_level_m")
        return self


def _embankment_materials(e: Embankment) -> list[str]:
    names = [e.core_material, e.shell_material]
    if e.filter_width_m > 0:
        names.append(e.filter_material)
    if e.toe_drain_length_m > 0:
        names.append(e.drain_material)
    if e.foundation_depth_m > 0:
        names.append(e.foundation_material)
        if e.concrete_under_core:
            names.append(e.concrete_material)
    return names


_SOURCE_TEXT: dict[str, str] = {}  # TOML text of each source read, to put line numbers on errors


def _line_of(text: str | None, loc: tuple) -> int | None:
    """Line (1-based) where the key at ``loc`` is written in the TOML text: the key inside the
    deepest table header that matches the start of ``loc`` (a heuristic for error messages)."""
    if not text or not loc:
        return None
    import re

    keys = [str(k) for k in loc if not isinstance(k, int)]
    lines = text.splitlines()
    table: list[str] = []
    best = None
    for n, raw in enumerate(lines, start=1):
        ln = raw.split("#", 1)[0].strip()
        m = re.match(r"^\[\[?\s*([^\]]+?)\s*\]\]?$", ln)
        if m:
            table = [p.strip().strip('"') for p in m.group(1).split(".")]
            if table == keys:
                best = n
            continue
        m = re.match(r'^"?([A-Za-z0-9_\-]+)"?\s*=', ln)
        if m and table + [m.group(1)] == keys[: len(table) + 1] and len(table) + 1 == len(keys):
            return n
    return best


def _format_validation_error(err: ValidationError, source: str) -> str:
    lines = [f"invalid scenario {source}:"]
    text = _SOURCE_TEXT.get(source)
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "(top level)"
        where = _line_of(text, e["loc"])
        if where is not None:
            loc = f"{loc} (line {where})"
        msg = e["msg"]
        ctx = e.get("ctx") or {}
        allowed = ", ".join(f"{k} {v}" for k, v in ctx.items() if k in ("gt", "ge", "lt", "le"))
        if e["type"] == "extra_forbidden":
            msg = "unknown key (typo?)"
        got = e.get("input")
        got_text = "" if isinstance(got, (dict, list)) or got is None else f" (got {got!r})"
        lines.append(f"  {loc}: {msg}{got_text}" + (f" [allowed: {allowed}]" if allowed else ""))
    return "\n".join(lines)


def load_linked_seepage_scenario(name: str, field: str) -> SeepageScenario:
    """The seepage scenario another scenario refers to (``"default"``: the built-in one); a
    missing file is an error naming the referring ``field``."""
    return _load(SeepageScenario, None if name == "default" else name, "data/default_seepage.toml",
                 field=field, allowed='"default" or a seepage scenario TOML')


def load_seepage_scenario(path: str | Path | None = None) -> SeepageScenario:
    """Read and validate a seepage scenario; ``None`` gives the built-in default section."""
    return _load(SeepageScenario, path, "data/default_seepage.toml")


def parse_seepage_scenario(data: dict, source: str = "<dict>") -> SeepageScenario:
    return _validate(SeepageScenario, data, source)


def _validate(model, data: dict, source: str):
    """Validate ``data`` as ``model``; errors become one InputError naming keys, values and lines."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError("scenario", _format_validation_error(exc, source)) from None


def _load(model, path, default_resource: str, field: str = "scenario", allowed: str | None = None):
    data, source = _read_toml(path, default_resource, field, allowed)
    return _validate(model, data, source)


# --- crack / pipe erosion scenario (``damcrack erosion crack``) --------------------------------

class CrackConduit(_Strict):
    kind: Literal["pipe", "crack"] = "crack"
    length_m: float = Field(gt=0, le=1e4, description="flow-path length through the soil")
    initial_size_m: float = Field(gt=0, le=100, description="pipe diameter or crack aperture")
    width_m: float = Field(1.0, gt=0, le=1e4, description="crack only: extent along the interface")
    eroding_walls: Literal[1, 2] = Field(1, description="crack only: 1 = soil against concrete, 2 = crack in soil")
    wall_roughness_m: float = Field(0.0, ge=0, le=1.0)
    minor_loss_coefficient: float = Field(0.0, ge=0, le=100, description="entrance + exit losses (≈ 1.5)")


class CrackSoil(_Strict):
    dry_density_kg_per_m3: float = Field(gt=100, le=3000)
    critical_shear_stress_Pa: float = Field(ge=0, le=1e4)
    erosion_coefficient_s_per_m: Optional[float] = Field(None, gt=0, le=1.0)
    erosion_rate_index: Optional[float] = Field(None, ge=0, le=12, description="I_HET = -log10(C_e)")

    @model_validator(mode="after")
    def _one_coefficient(self):
        if (self.erosion_coefficient_s_per_m is None) == (self.erosion_rate_index is None):
            raise ValueError("give exactly one of erosion_coefficient_s_per_m or erosion_rate_index")
        return self

    @property
    def coefficient(self) -> float:
        if self.erosion_coefficient_s_per_m is not None:
            return self.erosion_coefficient_s_per_m
        return 10.0 ** (-self.erosion_rate_index)


class CrackLoading(_Strict):
    head_drop_m: Optional[float] = Field(None, gt=0, le=1e3)
    seepage_scenario: Optional[str] = Field(
        None, description="seepage scenario TOML (or 'default') whose heads give the head drop")
    upstream_point_m: Optional[Point] = None
    downstream_point_m: Optional[Point] = None

    @model_validator(mode="after")
    def _source(self):
        if (self.head_drop_m is None) == (self.seepage_scenario is None):
            raise ValueError("give exactly one of head_drop_m or seepage_scenario")
        if self.seepage_scenario is not None and (self.upstream_point_m is None or self.downstream_point_m is None):
            raise ValueError("seepage_scenario needs upstream_point_m and downstream_point_m (the crack ends)")
        return self


class CrackBreach(_Strict):
    size_m: Optional[float] = Field(None, gt=0, le=100, description="breach when the diameter/aperture reaches this")
    flow_m3_per_s: Optional[float] = Field(None, gt=0, le=1e5)
    max_time_s: float = Field(30 * 86400.0, gt=0, le=1e10)


class Fluid(_Strict):
    density_kg_per_m3: float = Field(1000.0, gt=500, le=2000)
    viscosity_Pa_s: float = Field(1.0e-3, gt=1e-5, le=1.0)


class CrackScenario(_Strict):
    title: str = "damcrack crack erosion scenario"
    conduit: CrackConduit
    soil: CrackSoil
    loading: CrackLoading
    breach: CrackBreach = CrackBreach()
    fluid: Fluid = Fluid()

    @model_validator(mode="after")
    def _breach_size(self):
        if self.breach.size_m is not None and self.breach.size_m <= self.conduit.initial_size_m:
            raise ValueError(f"breach.size_m = {self.breach.size_m} must exceed conduit.initial_size_m = "
                             f"{self.conduit.initial_size_m}")
        return self


def _read_toml(path: str | Path, default_resource: str | None = None, field: str = "scenario",
               allowed: str | None = None) -> tuple[dict, str]:
    """The TOML at ``path`` (``None``: the package's ``default_resource``); a missing file is an
    error naming ``field`` (the key that gave the path, when another scenario did)."""
    if path is None:
        text = resources.files("damcrack").joinpath(default_resource).read_text("utf-8")
        source = "<built-in default>"
    else:
        p = Path(path)
        if not p.is_file():
            raise InputError(field, f"file not found: {p}", allowed)
        text = p.read_text("utf-8")
        source = str(p)
    _SOURCE_TEXT[source] = text
    try:
        return tomllib.loads(text), source
    except tomllib.TOMLDecodeError as exc:
        raise InputError("scenario", f"{source} is not valid TOML: {exc}") from None


def load_crack_scenario(path: str | Path | None = None) -> CrackScenario:
    """Read and validate a crack-erosion scenario; ``None`` gives the built-in default."""
    return _load(CrackScenario, path, "data/default_crack.toml")


# --- fines transport scenario (``damcrack fines``) ----------------------------------------------

class FinesZone(_Strict):
    """Fines parameters of one zone (or overlay). Unset fields take [fines.defaults]."""

    filter_coefficient_per_m: Optional[float] = Field(None, ge=0, le=1e6, description="Type I λ [1/m] (errata 2)")
    filter_rate_per_s: Optional[float] = Field(None, ge=0, le=10, description="Type I deposition rate k [1/s]; "
                                               "converted: ∂σ/∂t = k η C F")
    retention_capacity: Optional[float] = Field(None, gt=0, le=1, description="σ_m, volume of deposit per bulk volume")
    kinetics: Optional[Literal["constant", "linear", "quadratic", "power", "rsa"]] = None
    alpha: Optional[float] = Field(None, gt=0, le=4)
    filling_factor: Optional[float] = Field(None, ge=0, le=10, description="β_f in η = η0 − β_f σ")
    detachment_rate_per_s: Optional[float] = Field(None, ge=0, le=1)
    longitudinal_dispersivity_m: Optional[float] = Field(None, ge=0, le=1e3)
    transverse_dispersivity_m: Optional[float] = Field(None, ge=0, le=1e3)
    molecular_diffusion_m2_per_s: Optional[float] = Field(None, ge=0, le=1e-6)
    retardation: Optional[float] = Field(None, ge=1, le=1e6)
    porosity: Optional[float] = Field(None, gt=0, lt=1, description="defaults to the seepage material's porosity")
    clogging: Optional[Literal["none", "kozeny_carman", "linear_retained", "linear_suspended"]] = None
    clogging_zeta: Optional[float] = Field(None, ge=0, le=1)
    # Type II (per zone): collectors and site types
    collector_diameter_m: Optional[float] = Field(None, gt=0, le=1)
    attachment_efficiency: Optional[float] = Field(None, ge=0, le=1, description="α on favourable sites")
    unfavourable_attachment_efficiency: Optional[float] = Field(None, ge=0, le=1)
    favourable_fraction: Optional[float] = Field(None, ge=0, le=1, description="ε of Eq. 14")
    favourable_rate_m_per_s: Optional[float] = Field(None, ge=0, le=1, description="k_f; default from CFT")
    unfavourable_rate_m_per_s: Optional[float] = Field(None, ge=0, le=1, description="k_u; default from CFT")
    excluded_area_beta: Optional[float] = Field(None, gt=0, le=1e3, description="β of B = 1 − βθ (θ_max = 1/β)")


FINES_DEFAULTS = dict(filter_coefficient_per_m=0.0, retention_capacity=0.05, kinetics="linear", alpha=1.0,
                      filling_factor=1.0, detachment_rate_per_s=0.0, longitudinal_dispersivity_m=0.5,
                      transverse_dispersivity_m=0.05, molecular_diffusion_m2_per_s=1e-9, retardation=1.0,
                      clogging="kozeny_carman", clogging_zeta=0.9, collector_diameter_m=1e-3,
                      attachment_efficiency=1.0, unfavourable_attachment_efficiency=0.01, favourable_fraction=0.5,
                      excluded_area_beta=1.0 / 0.547)


class FinesSource(_Strict):
    region: str = Field("dislocation", description="zone or overlay name where the fines are mobilised")
    mode: Literal["initial", "rate", "crack"] = "initial"
    volume_m3_per_m: float = Field(0.05, gt=0, le=1e3, description="initial: fines volume per metre width")
    rate_m2_per_s: float = Field(1e-7, gt=0, le=1.0, description="rate: fines volume per metre width per second")
    duration_s: float = Field(86400.0, gt=0, description="rate: how long the source runs")
    crack_scenario: Optional[str] = Field(None, description="crack: scenario whose eroded mass rate feeds the source")
    crack_width_m: float = Field(1.0, gt=0, description="crack: width of section the eroded mass is spread over")


class FinesParticles(_Strict):
    """Type II particles (colloid filtration theory)."""

    diameter_m: float = Field(2e-6, gt=1e-9, le=1e-3)
    density_kg_per_m3: float = Field(2650.0, gt=1000, le=5000)
    hamaker_J: float = Field(1e-20, gt=0, le=1e-18)
    temperature_K: float = Field(288.0, gt=250, lt=373)
    velocity_enhancement: bool = True


class FinesClogging(_Strict):
    resolve_tolerance: float = Field(0.2, gt=0, le=10, description="re-solve the flow when some element's K "
                                     "changed by more than this fraction since the last solve")
    min_factor: float = Field(1e-4, gt=0, lt=1)


class FinesSettings(_Strict):
    model: Literal["type1", "type2"] = "type1"
    duration_s: float = Field(30 * 86400.0, gt=0, le=1e11)
    output_interval_s: float = Field(86400.0, gt=0)
    cfl: float = Field(0.4, gt=0, le=0.5)
    muscl: bool = True
    front_threshold: float = Field(1e-3, gt=0, lt=1, description="front = C above this fraction of the source C")
    source: FinesSource = FinesSource()
    particles: FinesParticles = FinesParticles()
    clogging: FinesClogging = FinesClogging()
    defaults: FinesZone = FinesZone()
    zones: dict[str, FinesZone] = {}


class FinesScenario(_Strict):
    title: str = "damcrack fines scenario"
    seepage_scenario: str = Field("default", description="seepage scenario TOML or 'default'")
    fines: FinesSettings = FinesSettings()


def load_fines_scenario(path: str | Path | None = None) -> FinesScenario:
    scn = _load(FinesScenario, path, "data/default_fines.toml")
    base = Path(path).parent if path is not None else None
    if base is not None and scn.seepage_scenario != "default" and not Path(scn.seepage_scenario).is_absolute():
        scn.seepage_scenario = str(base / scn.seepage_scenario)
    return scn


# --- whole assessment (``damcrack assess``) ------------------------------------------------------

class AssessCrack(_Strict):
    """The crack opened by the dynamic loading, along the dislocation; its head drop comes from the
    seepage solution at its two ends (the dislocation's ends at mid-thickness unless given)."""

    conduit: CrackConduit = CrackConduit(kind="crack", length_m=20.0, initial_size_m=0.002, width_m=2.0,
                                         eroding_walls=1, minor_loss_coefficient=1.5)
    length_from_section: bool = Field(True, description="take the length from the dislocation's ends")
    soil: CrackSoil = CrackSoil(dry_density_kg_per_m3=1700.0, critical_shear_stress_Pa=8.0, erosion_rate_index=4.0)
    breach: CrackBreach = CrackBreach(size_m=0.5, max_time_s=1728000.0)
    upstream_point_m: Optional[Point] = None
    downstream_point_m: Optional[Point] = None


class AssessFilters(_Strict):
    base: list[str] = Field(default_factory=lambda: ["builtin:clay_core.csv"], min_length=1,
                            description="base-soil gradation files ('builtin:NAME' for the package's)")
    filter: list[str] = Field(
        default_factory=lambda: ["builtin:sand_filter_fine.csv", "builtin:sand_filter_coarse.csv"], min_length=1)
    dispersive: bool = False
    permeability_factor: float = Field(5.0, ge=3, le=5)


class VerdictThresholds(_Strict):
    retained_sealing: float = Field(0.8, gt=0, le=1, description="capture retained/(retained + washed out) at or "
                                    "above which the fines seal")
    retained_erosion: float = Field(0.5, ge=0, lt=1, description="capture below which erosion goes on")
    dislocation_k_reduction: float = Field(0.2, ge=0, lt=1, description="mean K reduction in the dislocation "
                                           "that counts as clogging")
    leak_increase: float = Field(0.1, ge=0, description="relative rise of the leak flow that counts as growth")

    @model_validator(mode="after")
    def _ordered(self):
        if self.retained_erosion > self.retained_sealing:
            raise ValueError(f"retained_erosion = {self.retained_erosion:g} is above retained_sealing = "
                             f"{self.retained_sealing:g}: the capture that means erosion must not exceed the one that "
                             "means sealing")
        return self


class Uncertain(_Strict):
    parameter: str = Field(description="dotted path in this scenario, e.g. crack.soil.erosion_rate_index")
    distribution: Literal["normal", "lognormal", "uniform", "triangular"] = "uniform"
    mean: Optional[float] = None
    std: Optional[float] = Field(None, gt=0)
    low: Optional[float] = None
    high: Optional[float] = None
    mode: Optional[float] = None

    @model_validator(mode="after")
    def _params(self):
        need = {"normal": ("mean", "std"), "lognormal": ("mean", "std"), "uniform": ("low", "high"),
                "triangular": ("low", "high", "mode")}[self.distribution]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"{self.distribution} distribution of {self.parameter} needs {', '.join(missing)}")
        if self.distribution in ("uniform", "triangular") and not self.low < self.high:
            raise ValueError(f"{self.parameter}: low must be below high")
        return self


class AssessScenario(_Strict):
    title: str = "damcrack assessment"
    section: SeepageScenario
    reference_adaptive_levels: Optional[int] = Field(None, ge=0, le=12, description="adaptive levels of the "
                                                     "seepage before the dislocation (default: the section's own)")
    crack: AssessCrack = AssessCrack()
    fines: FinesSettings = FinesSettings()
    filters: AssessFilters = AssessFilters()
    verdict: VerdictThresholds = VerdictThresholds()
    uncertain: list[Uncertain] = []


def load_assess_scenario(path: str | Path | None = None) -> AssessScenario:
    scn = _load(AssessScenario, path, "data/default_assess.toml")
    base = Path(path).resolve().parent if path is not None else None
    scn.filters.base = [_resolve_data(p, base) for p in scn.filters.base]
    scn.filters.filter = [_resolve_data(p, base) for p in scn.filters.filter]
    # the curves are read after the seepage and fines runs: a missing file is reported now
    for role in ("base", "filter"):
        for i, f in enumerate(getattr(scn.filters, role)):
            if not Path(f).is_file():
                from .soils.gradation import packaged_curve_names

                raise InputError(f"filters.{role}[{i}]", f"file not found: {f}",
                                 f"a gradation CSV, or {', '.join(packaged_curve_names())}")
    return scn


def _resolve_data(p: str, base) -> str:
    if p.startswith("builtin:"):
        from .soils.gradation import packaged_dir

        return str(packaged_dir().joinpath(p.split(":", 1)[1]))
    q = Path(p)
    return str(q if q.is_absolute() or base is None else base / q)


# --- grain-scale scenario (``damcrack grains run``) ---------------------------------------------

BoundaryName = Literal["periodic", "wall", "inflow", "outflow"]
Vec3 = tuple[float, float, float]


class GrainsGrid(_Strict):
    cells: list[int] = Field(min_length=2, max_length=3, description="[nx, ny] (2D) or [nx, ny, nz]")
    spacing_m: float = Field(gt=0, le=10.0, description="cell size (cubic cells)")
    origin_m: Vec3 = (0.0, 0.0, 0.0)
    boundaries: dict[Literal["x", "y", "z"], tuple[BoundaryName, BoundaryName]] = {}
    inflow_velocity_m_per_s: dict[Literal["x_low", "x_high", "y_low", "y_high", "z_low", "z_high"], Vec3] = {}
    inflow_profile: dict[Literal["x_low", "x_high", "y_low", "y_high", "z_low", "z_high"],
                         Literal["uniform", "parabolic"]] = Field(
        {}, description="'parabolic': the inflow vector times 4 s (1 - s) across each wall-bounded transverse axis "
                        "(the vector is then the centre-line velocity)")

    @model_validator(mode="after")
    def _check(self):
        for key in self.inflow_profile:
            axis, side = key.split("_")
            if self.boundaries.get(axis, ("periodic", "periodic"))[0 if side == "low" else 1] != "inflow":
                raise ValueError(f"inflow_profile.{key}: that side is not an inflow boundary")
        for key, vec in self.inflow_velocity_m_per_s.items():
            axis, side = key.split("_")
            kind = self.boundaries.get(axis, ("periodic", "periodic"))[0 if side == "low" else 1]
            if kind != "inflow" and any(v != 0.0 for v in vec):
                # a wall side is at rest: a moving wall is an inflow side with zero normal velocity
                raise ValueError(f"inflow_velocity_m_per_s.{key}: that side is a {kind} boundary, whose velocity is "
                                 "zero; give a moving wall as an 'inflow' side with zero normal component")
        for n in self.cells:
            if n < 1 or n > 4096:
                raise ValueError(f"cells: {n} outside 1 to 4096")
        if len(self.cells) == 2 and self.boundaries.get("z", ("periodic", "periodic")) != ("periodic", "periodic"):
            raise ValueError("a 2D grid has no z boundaries")
        return self


class GrainsFluid(_Strict):
    density_kg_per_m3: float = Field(1000.0, gt=0, le=2e4)
    viscosity_pa_s: float = Field(1e-3, gt=0, le=1e4, description="dynamic viscosity")
    body_force_pa_per_m: Vec3 = Field((0.0, 0.0, 0.0), description="mean pressure gradient driving the flow")
    gravity_m_per_s2: Vec3 = (0.0, 0.0, 0.0)


class GrainsParticle(_Strict):
    center_m: list[float] = Field(min_length=2, max_length=3, description="centroid")
    shape: Literal["sphere", "ellipse", "polygon", "polyhedron"] = Field(
        "sphere", description="sphere (a disk in 2D); ellipse and convex polygon are 2D, convex polyhedron 3D "
                              "(DEM contacts: spheres/disks, or all 2D polygons)")
    radius_m: Optional[float] = Field(None, gt=0, le=10.0, description="sphere radius")
    semi_axes_m: Optional[list[float]] = Field(None, min_length=2, max_length=2, description="ellipse [a, b]")
    vertices_m: Optional[list[list[float]]] = Field(
        None, min_length=3, max_length=256,
        description="convex polygon [[x, y], ...] or polyhedron [[x, y, z], ...] (its convex hull) about any "
                    "origin; the centroid is placed at center_m")
    angle_deg: float = Field(0.0, ge=-360, le=360,
                             description="orientation: ellipse, polygon about z; polyhedron about rotation_axis")
    rotation_axis: Vec3 = Field((0.0, 0.0, 1.0), description="polyhedron: axis of the angle_deg rotation")
    density_kg_per_m3: float = Field(2650.0, gt=0, le=1e5)
    fixed: bool = False
    velocity_m_per_s: list[float] = Field([0.0, 0.0, 0.0], min_length=2, max_length=3)

    @model_validator(mode="after")
    def _shape_fields(self):
        need = {"sphere": "radius_m", "ellipse": "semi_axes_m", "polygon": "vertices_m",
                "polyhedron": "vertices_m"}[self.shape]
        if getattr(self, need) is None:
            raise ValueError(f"a {self.shape} particle needs {need}")
        for other in {"radius_m", "semi_axes_m", "vertices_m"} - {need}:
            if getattr(self, other) is not None:
                raise ValueError(f"{other} does not apply to a {self.shape} particle (it takes {need})")
        if self.semi_axes_m is not None and min(self.semi_axes_m) <= 0:
            raise ValueError("semi_axes_m must be positive")
        if self.vertices_m is not None and self.shape == "polygon":
            if any(len(v) != 2 for v in self.vertices_m):
                raise ValueError("vertices_m: each vertex of a polygon is [x, y]")
            from .grains.particles import polygon_properties

            polygon_properties(self.vertices_m)  # ValueError if degenerate or not convex
        if self.vertices_m is not None and self.shape == "polyhedron":
            if any(len(v) != 3 for v in self.vertices_m) or len(self.vertices_m) < 4:
                raise ValueError("vertices_m: a polyhedron needs at least 4 vertices [x, y, z]")
            if len(self.center_m) != 3:
                raise ValueError("a polyhedron is a 3D shape: center_m is [x, y, z]")
            if sum(a * a for a in self.rotation_axis) <= 0:
                raise ValueError("rotation_axis must not be zero")
            from .grains.particles import polyhedron_properties

            polyhedron_properties(self.vertices_m)  # ValueError if flat (the hull is taken: any points)
        return self


class GrainsNumerics(_Strict):
    cfl: float = Field(0.5, gt=0, le=0.85, description="Courant number of the adaptive step")
    viscous: Literal["auto", "crank-nicolson", "backward-euler", "explicit"] = "auto"
    advection: bool = True
    subsamples: int = Field(4, ge=1, le=16, description="sub-cell samples per direction for volume fractions")
    dt_max_s: Optional[float] = Field(None, gt=0)
    constraint: Literal["auto", "blend", "exact"] = "auto"
    constraint_tolerance: float = Field(1e-5, gt=0, le=1e-2)
    pressure_correction: Literal["auto", "incremental", "non-incremental"] = Field(
        "auto", description="incremental: steady states that do not depend on dt next to walls and open sides; auto uses it "
                "there with implicit viscosity and the exact multiplier (or no particles)")
    mirror_exact: bool = Field(False, description="bitwise mirror symmetry in x: x transforms by half-size products and "
                               "the particles' momentum integrals as correctly rounded sums; needs the blend "
                               "constraint and x sides of the same kind (walls or inflow)")


class GrainsRun(_Strict):
    end_time_s: Optional[float] = Field(None, gt=0)
    max_steps: Optional[int] = Field(None, ge=1, le=10_000_000)
    output_interval_s: Optional[float] = Field(None, gt=0)
    steady_tolerance: Optional[float] = Field(None, gt=0, lt=1)
    checkpoint_interval_steps: Optional[int] = Field(None, ge=1)


class GrainsContacts(_Strict):
    """DEM contacts between the particles and with the grid's wall sides, sub-stepped inside each
    fluid step (damcrack.grains.contacts; 2D convex polygons: damcrack.grains.polygon_contacts)."""

    model: Literal["linear", "hertz", "overlap-volume", "mean-depth-potential"] = Field(
        "linear", description="hertz for spheres/disks only; polygons take linear (on the mean overlap depth), "
                              "overlap-volume (the report's Eq. 51) or mean-depth-potential (the linear law as "
                              "the gradient of k_n delta^2 / 2, which conserves energy)")
    normal_stiffness: Optional[float] = Field(None, gt=0, le=1e15, description="linear, mean-depth-potential: k_n [N/m] "
                                              "(2D: per slab); overlap-volume: k_v [N/m^3]")
    normal_damping: float = Field(0.0, ge=0, le=1e15, description="overlap-volume: d_v [N s/m^4]")
    young_modulus_pa: float = Field(1.0e7, gt=0, le=1e13, description="hertz")
    poisson_ratio: float = Field(0.3, gt=-1, lt=0.5, description="hertz")
    restitution: float = Field(0.5, gt=0, le=1)
    friction: float = Field(0.5, ge=0, le=10)
    rolling_friction: float = Field(0.0, ge=0, le=1, description="spheres/disks only")
    tangential_stiffness_ratio: float = Field(2.0 / 7.0, gt=0, le=10)

    @model_validator(mode="after")
    def _check(self):
        if self.model != "hertz" and self.normal_stiffness is None:
            raise ValueError(f"normal_stiffness is required by the {self.model} model")
        return self

    def material(self):
        from .grains.contacts import ContactMaterial

        return ContactMaterial(model=self.model, young_modulus=self.young_modulus_pa, poisson_ratio=self.poisson_ratio,
                               restitution=self.restitution, friction=self.friction,
                               rolling_friction=self.rolling_friction, normal_stiffness=self.normal_stiffness,
                               normal_damping=self.normal_damping,
                               tangential_stiffness_ratio=self.tangential_stiffness_ratio)


class GrainsScenario(_Strict):
    """A grain-scale run: a canned case with parameters, or a custom grid + particles."""

    case: Literal["settling", "packed-bed", "cubic-array", "dkt", "cylinder-channel", "settling-frame",
                  "shear-rotation", "sphere-stream", "custom"] = "custom"
    parameters: dict[str, float | int | str] = {}
    grid: Optional[GrainsGrid] = None
    fluid: GrainsFluid = GrainsFluid()
    particles: list[GrainsParticle] = []
    numerics: GrainsNumerics = GrainsNumerics()
    run: Optional[GrainsRun] = None
    contacts: Optional[GrainsContacts] = None

    @model_validator(mode="after")
    def _check(self):
        if self.case == "custom" and self.grid is None:
            raise ValueError("a custom case needs a [grid] table")
        if self.case != "custom" and (self.grid is not None or self.particles or self.contacts is not None):
            raise ValueError(f"case {self.case!r} builds its own grid, particles and contacts; set [parameters] "
                             "instead")
        return self


def load_grains_scenario(path: str | Path) -> GrainsScenario:
    return _load(GrainsScenario, path, None)
