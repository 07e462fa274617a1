"""Physical parameters of the RWRL domains and the model edits that perturb them.

One table per domain (the Real-World RL Suite's, Dulac-Arnold et al. 2020): each parameter has a
nominal value, an allowed ``[low, high]`` range and an edit of the task's MJCF XML. Changing a
parameter rebuilds the MuJoCo model from the edited XML (:func:`perturbed_model_xml`); the
:class:`~sb3_mpac.envs.wrappers.PerturbationWrapper` does that at reset.

``perturb_spec`` forms (validated by :func:`parse_perturb_spec`):

- fixed value (evaluation, paper Table 4): ``{"param": "pole_length", "value": 1.2}``
  (``{"param": ..., "scheduler": "constant", "value": ...}`` is the same thing);
- domain randomization: ``{"param": "pole_length", "scheduler": "uniform", "min": 0.875,
  "max": 1.125, "period": 1}``: a new value ``U(min, max)`` is drawn at reset every ``period``
  episodes from the wrapper's generator, which ``reset(seed=...)`` seeds.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from dm_control.suite import cartpole, quadruped, walker
from lxml import etree

# Episode length (s) of the dm_control tasks; the quadruped floor is sized time_limit * speed.
_QUADRUPED_TIME_LIMIT = 20
_QUADRUPED_SPEEDS = {"walk": 0.5, "run": 5.0}
_QUADRUPED_LEGS = ("front_left", "front_right", "back_right", "back_left")

SCHEDULERS = ("constant", "uniform")


def _num(value: float) -> str:
    """Shortest exact text of a float for an XML attribute."""
    return repr(float(value))


def _find(root: etree._Element, path: str) -> etree._Element:
    element = root.find(path)
    if element is None:  # pragma: no cover - the dm_control XML changed under us
        raise RuntimeError(f"dm_control model has no element at {path!r}")
    return element


# ----------------------------------------------------------------------------- cartpole
def _pole_geom(root: etree._Element) -> etree._Element:
    return _find(root, "./default/default[@class='pole']/geom")


def _cartpole_pole_length(root: etree._Element, value: float) -> None:
    # RWRL: the pole's mass scales with its length, mass = L / 10.
    geom = _pole_geom(root)
    geom.set("fromto", f"0 0 0 0 0 {_num(value)}")
    geom.set("mass", _num(value / 10.0))


def _cartpole_pole_mass(root: etree._Element, value: float) -> None:
    _pole_geom(root).set("mass", _num(value))


def _cartpole_joint_damping(root: etree._Element, value: float) -> None:
    _find(root, "./default/default[@class='pole']/joint").set("damping", _num(value))


def _cartpole_slider_damping(root: etree._Element, value: float) -> None:
    _find(root, "./worldbody/body[@name='cart']/joint[@name='slider']").set("damping", _num(value))


# ----------------------------------------------------------------------------- walker
def _walker_torso_length(root: etree._Element, value: float) -> None:
    torso = _find(root, "./worldbody/body[@name='torso']")
    _find(torso, "./geom[@name='torso']").set("size", f"0.07 {_num(value)}")
    for side, y in (("right", "-.05"), ("left", ".05")):
        _find(torso, f"./body[@name='{side}_thigh']").set("pos", f"0 {y} {_num(-value)}")


def _walker_thigh_length(root: etree._Element, value: float) -> None:
    torso = _find(root, "./worldbody/body[@name='torso']")
    for side in ("right", "left"):
        thigh = _find(torso, f"./body[@name='{side}_thigh']")
        geom = _find(thigh, f"./geom[@name='{side}_thigh']")
        geom.set("pos", f"0 0 {_num(-value)}")
        geom.set("size", f"0.05 {_num(value)}")
        _find(thigh, f"./body[@name='{side}_leg']").set("pos", f"0 0 {_num(-(0.25 + 2.0 * value))}")


def _walker_joint_damping(root: etree._Element, value: float) -> None:
    # The root joints set damping="0" themselves, so only the six hinges change.
    _find(root, "./default/joint").set("damping", _num(value))


def _walker_contact_friction(root: etree._Element, value: float) -> None:
    # The default geom class covers the body geoms and the floor.
    _find(root, "./default/geom").set("friction", f"{_num(value)} .1 .1")


# ----------------------------------------------------------------------------- quadruped
def _quadruped_torso_density(root: etree._Element, value: float) -> None:
    _find(root, ".//geom[@name='torso']").set("density", _num(value))


def _quadruped_shin_length(root: etree._Element, value: float) -> None:
    v = _num(value)
    _find(root, ".//default[@class='knee']/geom").set("fromto", f"0 0 0 {v} 0 -{v}")
    for leg in _QUADRUPED_LEGS:
        _find(root, f".//body[@name='ankle_{leg}']").set("pos", f"{v} 0 -{v}")


def _quadruped_joint_damping(root: etree._Element, value: float) -> None:
    _find(root, "./default/default[@class='body']/joint").set("damping", _num(value))


def _quadruped_contact_friction(root: etree._Element, value: float) -> None:
    # As the RWRL suite: the toes' sliding friction, and the floor's friction "<value> .1 .1"
    # (torsional and rolling 0.1 as well; MuJoCo combines each coefficient by the larger of the two)
    _find(root, ".//default[@class='toe']/geom").set("friction", _num(value))
    _find(root, ".//geom[@name='floor']").set("friction", f"{_num(value)} .1 .1")


@dataclass(frozen=True)
class PerturbParam:
    """One physical parameter of a domain.

    :param name: parameter name as used in ``perturb_spec["param"]``
    :param nominal: value of the unperturbed task
    :param low: smallest allowed value
    :param high: largest allowed value
    :param edit: in-place edit of the parsed MJCF tree setting the parameter to a value
    """

    name: str
    nominal: float
    low: float
    high: float
    edit: Callable[[etree._Element, float], None]


def _table(*params: PerturbParam) -> dict[str, PerturbParam]:
    return {p.name: p for p in params}


#: Nominal value and allowed range of every parameter, per domain, as in the Real-World RL Suite
#: (Dulac-Arnold et al. 2020; its realworldrl_suite code).
PARAMETERS: dict[str, dict[str, PerturbParam]] = {
    "cartpole": _table(
        PerturbParam("pole_length", 1.0, 0.3, 3.0, _cartpole_pole_length),
        PerturbParam("pole_mass", 0.1, 0.1, 10.0, _cartpole_pole_mass),
        PerturbParam("joint_damping", 2e-6, 2e-6, 0.2, _cartpole_joint_damping),
        PerturbParam("slider_damping", 5e-4, 5e-4, 3.0, _cartpole_slider_damping),
    ),
    "walker": _table(
        PerturbParam("torso_length", 0.3, 0.1, 0.7, _walker_torso_length),
        PerturbParam("thigh_length", 0.225, 0.1, 0.7, _walker_thigh_length),
        PerturbParam("joint_damping", 0.1, 0.1, 10.0, _walker_joint_damping),
        PerturbParam("contact_friction", 0.7, 0.01, 2.0, _walker_contact_friction),
    ),
    "quadruped": _table(
        PerturbParam("torso_density", 1000.0, 500.0, 10000.0, _quadruped_torso_density),
        PerturbParam("shin_length", 0.25, 0.25, 2.0, _quadruped_shin_length),
        PerturbParam("joint_damping", 30.0, 10.0, 150.0, _quadruped_joint_damping),
        PerturbParam("contact_friction", 1.5, 0.1, 4.5, _quadruped_contact_friction),
    ),
}

DOMAIN_TASKS: dict[str, tuple[str, ...]] = {
    "cartpole": ("swingup",),
    "walker": ("walk", "run"),
    "quadruped": ("walk", "run"),
}


def check_domain_task(domain: str, task: str) -> None:
    """Raise ``ValueError`` unless ``domain``/``task`` is one of the RWRL tasks built here."""
    if domain not in DOMAIN_TASKS:
        raise ValueError(f"unknown domain {domain!r}; valid domains: {sorted(DOMAIN_TASKS)}")
    if task not in DOMAIN_TASKS[domain]:
        raise ValueError(f"unknown {domain} task {task!r}; valid tasks: {list(DOMAIN_TASKS[domain])}")


def base_model_xml(domain: str, task: str) -> bytes:
    """The dm_control task's own MJCF XML (what ``dm_control.suite.load`` builds).

    :param domain: ``"cartpole"``, ``"walker"`` or ``"quadruped"``
    :param task: the dm_control task name (``"swingup"``, ``"walk"``, ``"run"``)
    """
    check_domain_task(domain, task)
    if domain == "cartpole":
        return cartpole.get_model_and_assets()[0]
    if domain == "walker":
        return walker.get_model_and_assets()[0]
    return quadruped.make_model(floor_size=_QUADRUPED_TIME_LIMIT * _QUADRUPED_SPEEDS[task])


def get_param(domain: str, param: str) -> PerturbParam:
    """Look up a parameter; ``ValueError`` naming it and the valid ones if unknown."""
    if domain not in PARAMETERS:
        raise ValueError(f"unknown domain {domain!r}; valid domains: {sorted(PARAMETERS)}")
    table = PARAMETERS[domain]
    if param not in table:
        raise ValueError(f"unknown {domain} parameter {param!r}; valid parameters: {list(table)}")
    return table[param]


def check_value(domain: str, param: str, value: Any, what: str = "value") -> float:
    """Return ``value`` as a float after checking it lies in the parameter's allowed range."""
    spec = get_param(domain, param)
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{domain} {param} {what} must be a number, got {value!r}")
    value = float(value)
    if not spec.low <= value <= spec.high:
        raise ValueError(
            f"{domain} {param} {what} {value!r} is outside the allowed range [{spec.low}, {spec.high}]"
        )
    return value


def perturbed_model_xml(domain: str, task: str, param: str, value: float) -> bytes:
    """The task's MJCF XML with ``param`` set to ``value`` (checked against the allowed range)."""
    value = check_value(domain, param, value)
    root = etree.fromstring(base_model_xml(domain, task))
    get_param(domain, param).edit(root, value)
    return etree.tostring(root)


@dataclass(frozen=True)
class PerturbSpec:
    """A validated ``perturb_spec``.

    :param param: parameter name
    :param scheduler: ``"constant"`` (fixed ``value``) or ``"uniform"``
    :param value: the fixed value (``constant``) else ``None``
    :param low: lower end of the uniform draw (``uniform``) else ``None``
    :param high: upper end of the uniform draw (``uniform``) else ``None``
    :param period: episodes between two draws (``uniform``)
    """

    param: str
    scheduler: str
    value: float | None = None
    low: float | None = None
    high: float | None = None
    period: int = 1

    def sample(self, rng: np.random.Generator) -> float:
        """The value for a new period: the fixed value or a draw ``U(low, high)`` from ``rng``."""
        if self.scheduler == "constant":
            return float(self.value)  # type: ignore[arg-type]
        return float(rng.uniform(self.low, self.high))


_FIXED_KEYS = {"param", "value", "scheduler"}
_UNIFORM_KEYS = {"param", "scheduler", "min", "max", "period"}


def parse_perturb_spec(domain: str, spec: Mapping[str, Any] | PerturbSpec | None) -> PerturbSpec | None:
    """Validate a ``perturb_spec`` dict for ``domain``; ``None`` stays ``None`` (no perturbation).

    Raises ``ValueError`` naming the bad entry and what is valid for: unknown keys, an unknown
    parameter, an unknown scheduler, a value or bound outside the allowed range, ``min > max``,
    a period that is not a positive integer.
    """
    if spec is None or isinstance(spec, PerturbSpec):
        if isinstance(spec, PerturbSpec):
            get_param(domain, spec.param)
        return spec
    if not isinstance(spec, Mapping):
        raise ValueError(f"perturb_spec must be a dict or None, got {spec!r}")
    if "param" not in spec:
        raise ValueError(f"perturb_spec {dict(spec)!r} has no 'param'; valid: {list(PARAMETERS[domain])}")
    param = spec["param"]
    get_param(domain, param)
    scheduler = spec.get("scheduler", "constant")
    if scheduler not in SCHEDULERS:
        raise ValueError(
            f"unknown perturbation scheduler {scheduler!r}; valid schedulers: {list(SCHEDULERS)}"
        )
    valid_keys = _FIXED_KEYS if scheduler == "constant" else _UNIFORM_KEYS
    unknown = sorted(set(spec) - valid_keys)
    if unknown:
        raise ValueError(
            f"unknown perturb_spec key(s) {unknown} for scheduler {scheduler!r}; "
            f"valid keys: {sorted(valid_keys)}"
        )
    if scheduler == "constant":
        if "value" not in spec:
            raise ValueError(f"perturb_spec {dict(spec)!r} needs a 'value' for a fixed perturbation")
        return PerturbSpec(param, "constant", value=check_value(domain, param, spec["value"]))
    missing = [k for k in ("min", "max") if k not in spec]
    if missing:
        raise ValueError(f"uniform perturb_spec {dict(spec)!r} is missing {missing}")
    low = check_value(domain, param, spec["min"], "min")
    high = check_value(domain, param, spec["max"], "max")
    if low > high:
        raise ValueError(f"perturb_spec min {low!r} > max {high!r} for {param}")
    period = spec.get("period", 1)
    if isinstance(period, bool) or not isinstance(period, int | np.integer) or period < 1:
        raise ValueError(f"perturb_spec period must be a positive integer, got {period!r}")
    return PerturbSpec(param, "uniform", low=low, high=high, period=int(period))
