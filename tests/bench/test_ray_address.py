"""`--backend ray --address A` without a cluster at A: a typed error naming the argument, not a raw
ConnectionError (tested with a stand-in for the ray module, so it runs where ray is not installed)."""

import types

import pytest

from agrnav.bench import ray_backend
from agrnav.errors import AgrnavError


def _fake_ray(exc):
    def init(**kw):
        if "address" in kw:
            raise exc
    return types.SimpleNamespace(is_initialized=lambda: False, init=init, shutdown=lambda: None)


@pytest.mark.parametrize("exc", [ConnectionError("Could not find any running Ray instance"),
                                 RuntimeError("Failed to connect to GCS")])
def test_an_address_without_a_cluster_is_a_typed_error(monkeypatch, exc):
    monkeypatch.setattr(ray_backend, "_ray", lambda: _fake_ray(exc))
    with pytest.raises(AgrnavError, match=r"--address: expected a running Ray cluster at 'auto', found none"):
        ray_backend.run_trials_ray([1], "auto", 1, lambda s: s, lambda r, t: None, lambda *a: None)
