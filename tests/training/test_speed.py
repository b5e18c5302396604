"""speed.measure / compare: the figures are well-formed and the counted MACs match a hand count.
(No timing is asserted: speed is reported by benchmarks/bench_perception.py.)"""

import pytest
import torch
from torch import nn

from agrnav.errors import BadArgumentError
from agrnav.perception import build_model
from agrnav.training.speed import compare, count_macs, measure


def test_macs_of_a_conv_by_hand():
    class Tiny(nn.Module):
        def __init__(self):
            super().__init__()
            self.conv = nn.Conv3d(1, 4, 3, padding=1)

        def forward(self, x):
            return self.conv(x)

    assert count_macs(Tiny(), (5, 6, 7)) == 5 * 6 * 7 * 4 * 27
    assert count_macs(Tiny(), (5, 6, 7), batch=3) == 3 * 5 * 6 * 7 * 4 * 27


def test_head_macs_and_model_totals():
    head_per_voxel = 27 * 8 + 6 * 27 * 64 + 27 * 8 * 20  # conv_in, 3 branches x 2 convs, conv_out
    m = build_model("lmscnet_ss", grid_z=32)
    macs = count_macs(m, (256, 256, 32))
    head = 256 * 256 * 32 * head_per_voxel
    assert head < macs < 1.2 * head  # docs/facts.md section 2: ~90 % of the compute is in the 3D head
    assert 30e9 < macs < 40e9  # docs/facts.md section 2: about 34 GMAC per 256x256x32 frame


def test_measure_fields():
    r = measure("sconet", (16, 16, 8), warmup=1, iters=3)
    assert r["params"] == sum(p.numel() for p in build_model("sconet", grid_z=8).parameters())
    assert r["macs"] == count_macs(build_model("sconet", grid_z=8), (16, 16, 8))
    assert 0 < r["min_ms"] <= r["median_ms"] <= r["p90_ms"]
    assert r["fps"] == pytest.approx(1e3 / r["median_ms"])
    assert r["iters"] == 3 and r["grid"] == [16, 16, 8] and r["peak_mem_bytes"] >= 0
    r2 = measure("opnet", (8, 8, 8), batch=2, warmup=0, iters=1)
    assert r2["fps"] == pytest.approx(2e3 / r2["median_ms"]) and r2["batch"] == 2


def test_compare_interleaves_and_gives_ratios():
    out = compare(["sconet", "lmscnet_ss"], (16, 16, 8), warmup=0, iters=2)
    assert list(out) == ["sconet", "lmscnet_ss"]
    assert out["sconet"]["ratio"] == 1.0
    assert out["lmscnet_ss"]["ratio"] == pytest.approx(out["lmscnet_ss"]["median_ms"] / out["sconet"]["median_ms"])
    assert all(r["iters"] == 2 for r in out.values())


def test_bf16_on_cpu_runs():
    r = measure("opnet", (8, 8, 8), dtype="bf16", warmup=0, iters=1)
    assert r["dtype"] == "bf16"


@pytest.mark.parametrize("kwargs", [dict(grid=(16, 16)), dict(dtype="fp8"), dict(iters=0), dict(model_name="x")])
def test_bad_arguments(kwargs):
    args = dict(model_name="sconet", grid=(16, 16, 8), iters=1) | kwargs
    with pytest.raises(BadArgumentError):
        measure(**args)


def test_cuda_request_without_cuda():
    if torch.cuda.is_available():
        pytest.skip("CUDA present: the refusal path cannot be exercised")
    with pytest.raises(BadArgumentError, match="CUDA"):
        measure("sconet", (16, 16, 8), device="cuda")


def test_compare_dtypes_interleaves_precisions_of_one_model():
    from agrnav.training.speed import compare_dtypes

    out = compare_dtypes("sconet", (16, 16, 8), ["fp32", "bf16"], warmup=0, iters=2)
    assert list(out) == ["fp32", "bf16"] and [r["dtype"] for r in out.values()] == ["fp32", "bf16"]
    assert out["fp32"]["ratio"] == 1.0 and out["bf16"]["params"] == out["fp32"]["params"]
    assert out["bf16"]["ratio"] == pytest.approx(out["bf16"]["median_ms"] / out["fp32"]["median_ms"])
    with pytest.raises(BadArgumentError, match="dtype"):
        compare_dtypes("sconet", (16, 16, 8), ["fp32", "fp8"], iters=1)
    with pytest.raises(BadArgumentError, match="distinct"):
        compare_dtypes("sconet", (16, 16, 8), ["fp32", "fp32"], iters=1)


def test_timed_models_get_the_predictors_layout():
    from agrnav.perception.predictor import inference_layout
    from agrnav.perception.registry import build_model

    for dtype, device, want in ((torch.bfloat16, "cpu", True), (torch.float32, "cpu", False),
                                (torch.bfloat16, "meta", False)):
        model = inference_layout(build_model("sconet", grid_z=8), device, dtype)
        assert model.head.channels_last == want
        assert model.head.conv_out.weight.is_contiguous(memory_format=torch.channels_last_3d) == want


def test_speed_cli_times_several_precisions(capsys):
    from agrnav.cli import main

    assert main(["ssc", "speed", "--model", "opnet", "--grid", "8", "8", "8", "--dtype", "fp32", "bf16",
                 "--warmup", "1", "--iters", "1"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("opnet")]
    assert [r[1] for r in rows] == ["fp32", "bf16"]
    assert main(["ssc", "speed", "--compare", "sconet,opnet", "--grid", "8", "8", "8", "--dtype", "fp32", "bf16",
                 "--iters", "1"]) == 2
    assert "--compare" in capsys.readouterr().err
