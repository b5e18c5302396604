"""Model registry (timm style): a name -> a factory taking keyword arguments.

    model = build_model("sconet", grid_z=16)
    model = build_model("sconet", grid_z=16, in_channels=2)   # occupancy + observed free (our extension)
    model_names()  # ['lmscnet_ss', 'opnet', 'sconet', 'sconet_no_cca', 'sconet_no_dsc', 'sconet_no_mvit']

Keyword arguments are checked strictly (unknown keys and wrong types raise BadConfigError) because
they are stored in checkpoints and must rebuild exactly the same architecture.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from torch import nn

from agrnav.config import from_dict
from agrnav.errors import BadArgumentError
from agrnav.perception.lmscnet import LMSCNetSS
from agrnav.perception.opnet import OPNet, OPNetConfig
from agrnav.perception.sconet import SCONet, SCONetConfig
from agrnav.plugins import load_entry_points
from agrnav.registry import register

_MODELS: dict[str, Callable[..., nn.Module]] = {}


def register_model(name: str) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    """Decorator: register `factory(**kwargs) -> nn.Module` under `name`; the rule of `agrnav.registry`
    (the same function again is quiet, e.g. a plug-in loaded twice; another function under a taken name
    is a BadArgumentError naming both)."""

    def deco(factory: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        register(_MODELS, "model", name, factory)
        return factory

    return deco


def _register_entry_point(name: str, fn: Callable) -> None:
    """How an entry point of group `agrnav.models` that names a callable is registered (agrnav.plugins)."""
    register_model(name)(fn)


def model_names() -> list[str]:
    """Registered model names, sorted (entry points of group `agrnav.models` included; agrnav.plugins)."""
    load_entry_points("models", _register_entry_point)
    return sorted(_MODELS)


def build_model(name: str, **kwargs: Any) -> nn.Module:
    """Build the registered model `name`; an unknown name lists the registered ones."""
    load_entry_points("models", _register_entry_point)
    if name not in _MODELS:
        raise BadArgumentError(f"model name: expected one of {model_names()}, found {name!r}")
    return _MODELS[name](**kwargs)


def _reject_fixed(name: str, kwargs: dict, fixed: set[str]) -> None:
    clash = sorted(fixed & set(kwargs))
    if clash:
        raise BadArgumentError(f"model {name!r} kwargs: {clash} are fixed by this architecture; expected none "
                               f"of them, found {clash} (use 'sconet' to set the switches)")


def _sconet_variant(name: str, **switches: bool) -> None:
    @register_model(name)
    def factory(**kwargs: Any) -> nn.Module:
        _reject_fixed(name, kwargs, set(switches))
        return SCONet(from_dict(SCONetConfig, {**kwargs, **switches}, source=f"model {name!r} kwargs"))


_sconet_variant("sconet")
_sconet_variant("sconet_no_dsc", dsc=False)
_sconet_variant("sconet_no_cca", cca=False)
_sconet_variant("sconet_no_mvit", mvit=False)


@register_model("lmscnet_ss")
def _lmscnet_ss(**kwargs: Any) -> nn.Module:
    _reject_fixed("lmscnet_ss", kwargs, {"dsc", "cca", "mvit"})
    cfg = from_dict(SCONetConfig, {**kwargs, "dsc": False, "cca": False, "mvit": False},
                    source="model 'lmscnet_ss' kwargs")
    return LMSCNetSS(num_classes=cfg.num_classes, grid_z=cfg.grid_z, channels=cfg.channels,
                     in_channels=cfg.in_channels)


@register_model("opnet")
def _opnet(**kwargs: Any) -> nn.Module:
    return OPNet(from_dict(OPNetConfig, kwargs, source="model 'opnet' kwargs"))
