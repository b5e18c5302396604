"""SemanticKITTI file IO: byte layout, round trips, frames, splits, the Dataset and every bad input."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.datasets import semantic_kitti as sk
from agrnav.datasets.labels import LEARNING_MAP_INV
from agrnav.errors import BadArgumentError, BadInputFileError

SHAPE = (8, 8, 4)


def _rand_frame(rng, shape=SHAPE):
    grid = rng.random(shape) < 0.3
    classes = rng.integers(0, 20, size=shape).astype(np.uint8)
    raw = np.vectorize(LEARNING_MAP_INV.get)(classes).astype(np.uint16)
    invalid = rng.random(shape) < 0.2
    return grid, classes, raw, invalid


def _make_root(tmp_path, seqs=("00", "08"), frames=(0, 5), shape=SHAPE, seed=0, with_labels=True):
    rng = np.random.default_rng(seed)
    truth = {}
    for seq in seqs:
        for f in frames:
            grid, classes, raw, invalid = _rand_frame(rng, shape)
            vdir = tmp_path / "sequences" / seq / "voxels"
            if with_labels:
                sk.write_frame(vdir, f, grid, raw, invalid)
            else:
                sk.write_frame(vdir, f, grid)
            truth[(seq, f"{f:06d}")] = (grid, classes, invalid)
    return tmp_path, truth


# ----- byte layout ------------------------------------------------------------------------------
def test_bit_order_msb_first_and_c_order(tmp_path):
    g = np.zeros((2, 2, 4), dtype=bool)
    g[0, 0, 0] = True  # flat 0 -> bit 7 of byte 0
    g[0, 1, 3] = True  # flat 0*8 + 1*4 + 3 = 7 -> bit 0 of byte 0
    g[1, 0, 1] = True  # flat 8 + 1 = 9 -> byte 1, bit 6
    p = sk.write_bin(tmp_path / "a.bin", g)
    assert p.read_bytes() == bytes([0b1000_0001, 0b0100_0000])
    np.testing.assert_array_equal(sk.read_bin(p, (2, 2, 4)), g)


def test_label_little_endian_c_order(tmp_path):
    raw = np.arange(2 * 3 * 2, dtype=np.uint16).reshape(2, 3, 2) * 257 + 1
    p = sk.write_label(tmp_path / "a.label", raw)
    data = p.read_bytes()
    assert data[:4] == bytes([1, 0, 2, 1])  # 1 and 258, low byte first
    x, y, z = 1, 2, 1
    flat = x * 3 * 2 + y * 2 + z
    assert int.from_bytes(data[2 * flat:2 * flat + 2], "little") == int(raw[x, y, z])
    np.testing.assert_array_equal(sk.read_label(p, (2, 3, 2)), raw)


def test_default_shape_byte_counts(tmp_path):
    assert sk.packed_nbytes() == 262_144 and sk.label_nbytes() == 4_194_304
    rng = np.random.default_rng(3)
    g = rng.random(sk.DEFAULT_SHAPE) < 0.1
    raw = rng.integers(0, 65536, size=sk.DEFAULT_SHAPE).astype(np.uint16)
    pb, pl = sk.write_bin(tmp_path / "x.bin", g), sk.write_label(tmp_path / "x.label", raw)
    assert pb.stat().st_size == 262_144 and pl.stat().st_size == 4_194_304
    np.testing.assert_array_equal(sk.read_bin(pb), g)
    np.testing.assert_array_equal(sk.read_label(pl), raw)
    # flat index x*8192 + y*32 + z
    flat = np.flatnonzero(np.unpackbits(np.frombuffer(pb.read_bytes(), np.uint8)))
    np.testing.assert_array_equal(flat, np.sort(np.ravel_multi_index(np.nonzero(g), sk.DEFAULT_SHAPE)))
    i, j, k = np.argwhere(g)[0]
    assert flat[0] == i * 8192 + j * 32 + k


@settings(max_examples=30, deadline=None)
@given(st.tuples(st.integers(1, 7), st.integers(1, 7), st.integers(1, 9)), st.integers(0, 2**32 - 1))
def test_round_trip_any_shape_byte_exact(shape, seed):
    import tempfile
    from pathlib import Path

    rng = np.random.default_rng(seed)
    g = rng.random(shape) < 0.5
    raw = rng.integers(0, 65536, size=shape).astype(np.uint16)
    with tempfile.TemporaryDirectory() as d:
        pb = sk.write_bin(Path(d) / "g.bin", g)
        assert pb.stat().st_size == -(-np.prod(shape) // 8)
        back = sk.read_bin(pb, shape)
        np.testing.assert_array_equal(back, g)
        data = pb.read_bytes()
        assert sk.write_bin(Path(d) / "h.bin", back).read_bytes() == data  # byte-exact
        pl = sk.write_label(Path(d) / "g.label", raw)
        np.testing.assert_array_equal(sk.read_label(pl, shape), raw)
        assert sk.write_label(Path(d) / "h.label", sk.read_label(pl, shape)).read_bytes() == pl.read_bytes()


def test_write_bin_casts_dtypes_without_mutation(tmp_path):
    f = np.array([[[0.0, 0.5, -2.0, 0.0]]])
    u = np.array([[[0, 3, 1, 0]]], dtype=np.uint8)
    before = f.copy()
    a = sk.write_bin(tmp_path / "f.bin", f).read_bytes()
    b = sk.write_bin(tmp_path / "u.bin", u).read_bytes()
    assert a == b == bytes([0b0110_0000])
    np.testing.assert_array_equal(f, before)
    # all-zero and all-one grids are fine
    for val in (0, 1):
        g = np.full(SHAPE, val, dtype=bool)
        np.testing.assert_array_equal(sk.read_bin(sk.write_bin(tmp_path / f"{val}.bin", g), SHAPE), g)


# ----- bad inputs (docs/bad_inputs.md rows 9, 10) ----------------------------------------------------
def test_truncated_bin_names_file_and_sizes(tmp_path):
    p = tmp_path / "000000.bin"
    p.write_bytes(b"\0" * 262_143)
    with pytest.raises(BadInputFileError, match=r"000000\.bin.*262144 bytes.*found 262143 bytes"):
        sk.read_bin(p)


def test_wrong_shape_grid_is_wrong_size(tmp_path):
    p = sk.write_bin(tmp_path / "a.bin", np.zeros((256, 256, 31), bool))
    with pytest.raises(BadInputFileError, match="expected 262144 bytes.*found 253952"):
        sk.read_bin(p)


def test_truncated_label(tmp_path):
    p = tmp_path / "000000.label"
    p.write_bytes(b"\0" * 100)
    with pytest.raises(BadInputFileError, match=r"000000\.label.*4194304 bytes.*found 100"):
        sk.read_label(p)


def test_missing_file(tmp_path):
    with pytest.raises(BadInputFileError, match=r"nope\.bin.*not found"):
        sk.read_bin(tmp_path / "nope.bin", SHAPE)


def test_bad_arguments():
    with pytest.raises(BadArgumentError, match="3-D"):
        sk.pack_grid(np.zeros((4, 4)))
    with pytest.raises(BadArgumentError, match="shape"):
        sk.packed_nbytes((8, 8))
    with pytest.raises(BadArgumentError, match="shape"):
        sk.packed_nbytes((8, 0, 4))
    for bad in (("8", "8", "4"), (8.0, 8, 4), (True, 8, 4), 8):
        with pytest.raises(BadArgumentError, match="3 positive integers"):
            sk.packed_nbytes(bad)
    assert sk.packed_nbytes(np.array([8, 8, 4])) == 32 and sk.packed_nbytes((3, 1, 1)) == 1
    with pytest.raises(BadArgumentError, match="frame_id"):
        sk.frame_name("5")
    with pytest.raises(BadArgumentError, match="frame_id"):
        sk.frame_name(-1)
    with pytest.raises(BadArgumentError, match="sequence"):
        sk.sequence_name("8")
    with pytest.raises(BadArgumentError, match="dtype"):
        sk.write_label("/nonexistent/x.label", np.zeros(SHAPE, np.float32))
    with pytest.raises(BadArgumentError, match="65535"):
        sk.write_label("/nonexistent/x.label", np.full(SHAPE, 70000))
    assert sk.frame_name(5) == "000005" and sk.sequence_name(8) == "08"


def test_missing_partner_files(tmp_path):
    rng = np.random.default_rng(1)
    grid, _, raw, invalid = _rand_frame(rng)
    vdir = tmp_path / "v"
    sk.write_frame(vdir, 0, grid, raw, invalid)
    (vdir / "000000.invalid").unlink()
    with pytest.raises(BadInputFileError, match=r"000000\.invalid: expected a \.invalid file beside 000000\.label"):
        sk.read_frame(vdir, 0, SHAPE)
    sk.write_frame(vdir, 5, grid, raw, invalid)
    (vdir / "000005.label").unlink()
    with pytest.raises(BadInputFileError, match=r"000005\.label: expected a \.label file"):
        sk.read_frame(vdir, 5, SHAPE)
    sk.write_frame(vdir, 10, grid, raw, invalid)
    (vdir / "000010.bin").unlink()
    with pytest.raises(BadInputFileError, match=r"000010\.bin.*not found"):
        sk.read_frame(vdir, 10, SHAPE)
    sk.write_frame(vdir, 15, grid)
    assert sk.read_frame(vdir, 15, SHAPE).label is None
    with pytest.raises(BadInputFileError, match=r"000015\.label: expected ground-truth"):
        sk.read_frame(vdir, 15, SHAPE, require_labels=True)
    with pytest.raises(BadArgumentError, match="together"):
        sk.write_frame(vdir, 20, grid, label=raw)


def test_unknown_labels_ignored_or_strict(tmp_path):
    grid = np.ones(SHAPE, bool)
    raw = np.full(SHAPE, 40, np.uint16)  # road
    raw[0, 0, 0] = 2  # not a SemanticKITTI id
    raw[1, 0, 0] = 52  # other-structure: known, but not scored
    raw[2, 0, 0] = 0
    invalid = np.zeros(SHAPE, bool)
    invalid[3, 0, 0] = True
    sk.write_frame(tmp_path, 0, grid, raw, invalid)
    frame = sk.read_frame(tmp_path, 0, SHAPE)
    t = frame.target()
    assert t[0, 0, 0] == 255 and t[1, 0, 0] == 255 and t[2, 0, 0] == 0 and t[3, 0, 0] == 255 and t[4, 0, 0] == 9
    assert (t == 9).sum() == t.size - 4
    with pytest.raises(BadInputFileError, match=r"000000\.label: expected raw ids from LEARNING_MAP, found .*\[2\]"):
        sk.read_frame(tmp_path, 0, SHAPE, strict_labels=True)


def test_every_reader_words_many_unknown_ids_alike(tmp_path):
    # Twelve unknown raw ids (2..9, 12, 14, 17, 19 are not SemanticKITTI ids): every strict reader names its file,
    # lists the first ten in order and counts the rest, in the one wording of labels.unknown_raw_ids_message.
    raw = np.full(SHAPE, 40, np.uint16)
    unknown = [2, 3, 4, 5, 6, 7, 8, 9, 12, 14, 17, 19]
    raw.flat[:len(unknown)] = unknown[::-1]
    sk.write_frame(tmp_path, 0, np.ones(SHAPE, bool), raw, np.zeros(SHAPE, bool))
    sk.write_label(sk.prediction_path(tmp_path, 8, 0), raw)
    first_ten = re.escape(str(unknown[:10]))
    for call in (lambda: sk.read_frame(tmp_path, 0, SHAPE, strict_labels=True),
                 lambda: sk.read_target(tmp_path, 0, SHAPE, strict_labels=True),
                 lambda: sk.read_prediction(tmp_path, 8, 0, SHAPE)):
        with pytest.raises(BadInputFileError,
                           match=rf"000000\.label: expected raw ids from LEARNING_MAP, found unknown ids "
                                 rf"{first_ten} \(and 2 more\)$"):
            call()


def test_read_frame_round_trip_with_occluded(tmp_path):
    rng = np.random.default_rng(2)
    grid, classes, raw, invalid = _rand_frame(rng)
    occ = rng.random(SHAPE) < 0.5
    sk.write_frame(tmp_path, 35, grid, raw, invalid, occ)
    fr = sk.read_frame(tmp_path, "000035", SHAPE)
    np.testing.assert_array_equal(fr.input, grid)
    np.testing.assert_array_equal(fr.label, raw)
    np.testing.assert_array_equal(fr.invalid, invalid)
    np.testing.assert_array_equal(fr.occluded, occ)
    want = classes.copy()
    want[invalid] = 255
    np.testing.assert_array_equal(fr.target(), want)


def test_root_without_sequences(tmp_path):
    (tmp_path / "other").mkdir()
    with pytest.raises(BadInputFileError, match=r"sequences: expected a 'sequences' folder.*\['other'\]"):
        sk.SemanticKittiDataset(tmp_path, split="train", shape=SHAPE)
    with pytest.raises(BadInputFileError, match="no such folder"):
        sk.SemanticKittiDataset(tmp_path / "missing", shape=SHAPE)


def test_empty_sequence_folder(tmp_path):
    (tmp_path / "sequences" / "08" / "voxels").mkdir(parents=True)
    with pytest.raises(BadInputFileError, match=r"08[/\\]voxels: expected at least one XXXXXX\.bin"):
        sk.SemanticKittiDataset(tmp_path, split="valid", shape=SHAPE)
    (tmp_path / "sequences" / "00").mkdir(parents=True)
    with pytest.raises(BadInputFileError, match=r"00[/\\]voxels: expected a voxels folder"):
        sk.SemanticKittiDataset(tmp_path, sequences=["00"], shape=SHAPE)


def test_split_resolution(tmp_path):
    root, _ = _make_root(tmp_path, seqs=("00", "03", "08"))
    assert sk.resolve_sequences(root, "train") == ["00", "03"]
    ds = sk.SemanticKittiDataset(root, split="train", shape=SHAPE)
    assert ds.sequences == ["00", "03"] and ds.skipped_sequences == ["01", "02", "04", "05", "06", "07", "09", "10"]
    assert sk.SemanticKittiDataset(root, sequences=["03"], shape=SHAPE).skipped_sequences == []
    assert sk.resolve_sequences(root, "valid") == ["08"]
    with pytest.raises(BadInputFileError, match="split 'test'"):
        sk.resolve_sequences(root, "test")
    with pytest.raises(BadInputFileError, match="sequence folder '05'"):
        sk.resolve_sequences(root, sequences=["00", 5])
    with pytest.raises(BadArgumentError, match="split"):
        sk.resolve_sequences(root, "val")
    with pytest.raises(BadArgumentError, match="both"):
        sk.resolve_sequences(root, "train", ["00"])
    assert sk.SPLITS["train"] == ("00", "01", "02", "03", "04", "05", "06", "07", "09", "10")
    assert sk.SPLITS["test"] == tuple(str(i) for i in range(11, 22))


# ----- predictions -----------------------------------------------------------------------------------
def test_prediction_round_trip_writes_raw_ids(tmp_path):
    rng = np.random.default_rng(4)
    classes = rng.integers(0, 20, size=SHAPE).astype(np.uint8)
    p = sk.write_prediction(tmp_path, 8, 5, classes)
    assert p == tmp_path / "sequences" / "08" / "predictions" / "000005.label"
    raw = sk.read_label(p, SHAPE)
    np.testing.assert_array_equal(raw, np.vectorize(LEARNING_MAP_INV.get)(classes))
    np.testing.assert_array_equal(sk.read_prediction(tmp_path, "08", "000005", SHAPE), classes)
    # int64 input is accepted too
    sk.write_prediction(tmp_path, 8, 10, classes.astype(np.int64))
    np.testing.assert_array_equal(sk.read_prediction(tmp_path, 8, 10, SHAPE), classes)


def test_prediction_bad_inputs(tmp_path):
    with pytest.raises(BadArgumentError, match=r"write_prediction.*found \[255\]"):
        sk.write_prediction(tmp_path, 8, 0, np.full(SHAPE, 255, np.uint8))
    with pytest.raises(BadInputFileError, match=r"000000\.label: expected a prediction file"):
        sk.read_prediction(tmp_path, 8, 0, SHAPE)
    bad = np.full(SHAPE, 40, np.uint16)
    bad[0, 0, 0] = 9999
    sk.write_label(sk.prediction_path(tmp_path, 8, 0), bad)
    with pytest.raises(BadInputFileError, match=r"predictions[/\\]000000\.label.*\[9999\]"):
        sk.read_prediction(tmp_path, 8, 0, SHAPE)


# ----- Dataset ---------------------------------------------------------------------------------------
def test_dataset_items(tmp_path):
    torch = pytest.importorskip("torch")
    root, truth = _make_root(tmp_path, seqs=("00", "01", "08"), frames=(0, 5, 10))
    ds = sk.SemanticKittiDataset(root, split="train", shape=SHAPE)
    assert len(ds) == 6
    assert ds.frames == [("00", "000000"), ("00", "000005"), ("00", "000010"),
                         ("01", "000000"), ("01", "000005"), ("01", "000010")]
    for i, key in enumerate(ds.frames):
        x, y = ds[i]
        assert x.dtype == torch.float32 and tuple(x.shape) == (1, *SHAPE)
        assert y.dtype == torch.int64 and tuple(y.shape) == SHAPE
        grid, classes, invalid = truth[key]
        np.testing.assert_array_equal(x[0].numpy(), grid.astype(np.float32))
        want = classes.astype(np.int64)
        want[invalid] = 255
        np.testing.assert_array_equal(y.numpy(), want)
    assert len(sk.SemanticKittiDataset(root, split="valid", shape=SHAPE)) == 3
    assert len(sk.SemanticKittiDataset(root, sequences=["08", "00"], shape=SHAPE)) == 6
    with pytest.raises(IndexError):
        ds[6]
    loader = torch.utils.data.DataLoader(ds, batch_size=4)
    xb, yb = next(iter(loader))
    assert tuple(xb.shape) == (4, 1, *SHAPE) and tuple(yb.shape) == (4, *SHAPE)


def test_dataset_test_split_has_ignore_targets(tmp_path):
    pytest.importorskip("torch")
    root, _ = _make_root(tmp_path, seqs=("11",), frames=(0,), with_labels=False)
    x, y = sk.SemanticKittiDataset(root, split="test", shape=SHAPE)[0]
    assert (y == 255).all()
    # a train sequence without labels is an error, not silent ignore
    root2, _ = _make_root(tmp_path / "b", seqs=("00",), frames=(0,), with_labels=False)
    with pytest.raises(BadInputFileError, match="expected ground-truth"):
        sk.SemanticKittiDataset(root2, split="train", shape=SHAPE)[0]


def test_flip_xy_exact():
    a = np.arange(2 * 3 * 2).reshape(2, 3, 2)
    b = a * 10
    fa, fb = sk.flip_xy(a, b, True, False)
    np.testing.assert_array_equal(fa, a[::-1])
    np.testing.assert_array_equal(fb, b[::-1])
    fa, fb = sk.flip_xy(a, b, True, True)
    np.testing.assert_array_equal(fa, a[::-1, ::-1])
    assert fa[0, 0, 1] == a[1, 2, 1]  # z untouched
    fa, fb = sk.flip_xy(a, b, False, False)
    np.testing.assert_array_equal(fa, a)
    # batched [1, X, Y, Z] input flips the same axes
    fa, _ = sk.flip_xy(a[None], b, False, True)
    np.testing.assert_array_equal(fa[0], a[:, ::-1])


def test_dataset_augmentation_consistent_and_reproducible(tmp_path):
    pytest.importorskip("torch")
    root, truth = _make_root(tmp_path, seqs=("00",), frames=tuple(range(0, 60, 5)))
    plain = sk.SemanticKittiDataset(root, split="train", shape=SHAPE)
    aug = sk.SemanticKittiDataset(root, split="train", shape=SHAPE, augment=True, seed=7)
    aug2 = sk.SemanticKittiDataset(root, split="train", shape=SHAPE, augment=True, seed=7)
    seen = set()
    for i in range(len(plain)):
        x0, y0 = plain[i]
        x1, y1 = aug[i]
        fx, fy = sk.flip_choice(7, 0, i)
        seen.add((fx, fy))
        ex, ey = sk.flip_xy(x0.numpy(), y0.numpy(), fx, fy)
        np.testing.assert_array_equal(x1.numpy(), ex)  # input and target flipped identically
        np.testing.assert_array_equal(y1.numpy(), ey)
        np.testing.assert_array_equal(aug2[i][1].numpy(), y1.numpy())
    assert len(seen) >= 3  # 12 frames draw more than one flip combination
    epochs = {sk.flip_choice(7, e, 0) for e in range(20)}
    assert len(epochs) > 1  # set_epoch changes the draw
    aug.set_epoch(3)
    fx, fy = sk.flip_choice(7, 3, 0)
    np.testing.assert_array_equal(aug[0][1].numpy(), sk.flip_xy(plain[0][0].numpy(), plain[0][1].numpy(), fx, fy)[1])


def test_import_without_torch_side_effect():
    import subprocess
    import sys

    code = "import sys, agrnav.datasets, agrnav.metrics; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# ----- the .free extension, 2-channel items and never-observed masks ------------------------------------
def _loop_root(tmp_path, frames=tuple(range(0, 60, 5)), seed=3, free=True, occluded=True):
    """Frames like the simulator's loop writes them: .free = observed free, .occluded = never observed
    (neither occupied nor free), disjoint from the input."""
    rng = np.random.default_rng(seed)
    truth = {}
    for f in frames:
        grid, classes, raw, invalid = _rand_frame(rng)
        free_grid = (rng.random(SHAPE) < 0.5) & ~grid
        unobserved = ~grid & ~free_grid
        sk.write_frame(tmp_path / "sequences" / "00" / "voxels", f, grid, raw, invalid,
                       occluded=unobserved if occluded else None, free=free_grid if free else None)
        truth[f"{f:06d}"] = (grid, free_grid, unobserved, classes, invalid)
    return tmp_path, truth


def test_free_file_round_trip_byte_exact_like_bin(tmp_path):
    rng = np.random.default_rng(5)
    grid, _, raw, invalid = _rand_frame(rng)
    free = (rng.random(SHAPE) < 0.4) & ~grid
    paths = sk.write_frame(tmp_path, 7, grid, raw, invalid, free=free)
    assert paths["free"] == sk.frame_paths(tmp_path, 7)["free"] == tmp_path / "000007.free"
    assert paths["free"].read_bytes() == np.packbits(free.reshape(-1)).tobytes()  # the .bin format, MSB first
    assert paths["free"].stat().st_size == sk.packed_nbytes(SHAPE)
    fr = sk.read_frame(tmp_path, 7, SHAPE)
    np.testing.assert_array_equal(fr.free, free)
    np.testing.assert_array_equal(sk.read_free(paths["free"], SHAPE), free)
    np.testing.assert_array_equal(fr.input, grid)
    assert fr.occluded is None
    # absent file: Frame.free is None; a wrong shape is refused before anything is written
    sk.write_frame(tmp_path, 8, grid)
    assert sk.read_frame(tmp_path, 8, SHAPE).free is None
    with pytest.raises(BadArgumentError, match=r"write_frame: free: expected shape \(8, 8, 4\), found \(8, 8\)"):
        sk.write_frame(tmp_path, 9, grid, free=np.zeros((8, 8), bool))
    assert not sk.frame_paths(tmp_path, 9)["bin"].exists()
    # a truncated .free names the file and the sizes
    paths["free"].write_bytes(b"\0" * 3)
    with pytest.raises(BadInputFileError, match=r"000007\.free: expected 32 bytes .* found 3 bytes"):
        sk.read_frame(tmp_path, 7, SHAPE)


def test_two_channel_items_stack_bin_and_free(tmp_path):
    import torch
    root, truth = _loop_root(tmp_path)
    ds = sk.SemanticKittiDataset(root, split="train", shape=SHAPE, in_channels=2)
    for i, (_, fid) in enumerate(ds.frames):
        x, y = ds[i]
        grid, free, _, classes, invalid = truth[fid]
        assert x.dtype == torch.float32 and tuple(x.shape) == (2, *SHAPE)
        np.testing.assert_array_equal(x[0].numpy(), grid)
        np.testing.assert_array_equal(x[1].numpy(), free)
        want = classes.astype(np.int64)
        want[invalid] = 255
        np.testing.assert_array_equal(y.numpy(), want)
    xb, yb = next(iter(torch.utils.data.DataLoader(ds, batch_size=3)))
    assert tuple(xb.shape) == (3, 2, *SHAPE) and tuple(yb.shape) == (3, *SHAPE)
    # the 1-channel view of the same data is today's item
    x1, _ = sk.SemanticKittiDataset(root, split="train", shape=SHAPE)[0]
    assert tuple(x1.shape) == (1, *SHAPE) and torch.equal(x1[0], ds[0][0][0])


def test_two_channel_dataset_without_free_names_the_file(tmp_path):
    root, _ = _loop_root(tmp_path, frames=(0, 5), free=False)
    ds = sk.SemanticKittiDataset(root, split="train", shape=SHAPE, in_channels=2)
    with pytest.raises(BadInputFileError, match=r"sequences[/\\]00[/\\]voxels[/\\]000000\.free: expected the "
                                                  r"observed-free .free file .* found none"):
        ds[0]
    for bad in (0, 3, True, "2"):
        with pytest.raises(BadArgumentError, match=r"in_channels: expected 1 \(occupancy\) or 2"):
            sk.SemanticKittiDataset(root, split="train", shape=SHAPE, in_channels=bad)


def test_unobserved_mask_items_and_the_missing_file_default(tmp_path):
    import torch
    root, truth = _loop_root(tmp_path, frames=(0, 5))
    ds = sk.SemanticKittiDataset(root, split="train", shape=SHAPE, in_channels=2, with_unobserved=True)
    x, y, unobserved = ds[1]
    assert unobserved.dtype == torch.bool and tuple(unobserved.shape) == SHAPE
    np.testing.assert_array_equal(unobserved.numpy(), truth["000005"][2])
    # in loop data the three are a partition: occupied, observed free, never observed
    assert torch.equal(x[0].bool() ^ x[1].bool() ^ unobserved, torch.ones(SHAPE, dtype=torch.bool))
    _, _, u2 = next(iter(torch.utils.data.DataLoader(ds, batch_size=2)))
    assert u2.dtype == torch.bool and tuple(u2.shape) == (2, *SHAPE)
    root2, _ = _loop_root(tmp_path / "b", frames=(0,), occluded=False)
    _, _, none = sk.SemanticKittiDataset(root2, split="train", shape=SHAPE, with_unobserved=True)[0]
    assert not none.any()


def test_flips_are_identical_across_channels_target_and_mask(tmp_path):
    root, _ = _loop_root(tmp_path)
    plain = sk.SemanticKittiDataset(root, split="train", shape=SHAPE, in_channels=2, with_unobserved=True)
    aug = sk.SemanticKittiDataset(root, split="train", shape=SHAPE, in_channels=2, with_unobserved=True,
                                  augment=True, seed=11)
    aug.set_epoch(2)
    seen = set()
    for i in range(len(plain)):
        x0, y0, u0 = (t.numpy() for t in plain[i])
        x1, y1, u1 = (t.numpy() for t in aug[i])
        fx, fy = sk.flip_choice(11, 2, i)
        seen.add((fx, fy))
        sl = (slice(None, None, -1 if fx else 1), slice(None, None, -1 if fy else 1))
        np.testing.assert_array_equal(x1, x0[(slice(None), *sl)])  # both channels: x, y axes 1, 2
        np.testing.assert_array_equal(y1, y0[sl])
        np.testing.assert_array_equal(u1, u0[sl])
        # the flipped triple is still a partition
        assert np.all(x1[0].astype(bool) ^ x1[1].astype(bool) ^ u1)
    assert len(seen) >= 3


def test_flip_xy_flips_extra_masks_the_same_way():
    a = np.arange(2 * 3 * 4 * 2).reshape(2, 3, 4, 2)  # [C, X, Y, Z]
    b, m = a[0] * 10, a[1] % 2 == 0
    fa, fb, fm = sk.flip_xy(a, b, True, True, m)
    np.testing.assert_array_equal(fa, a[:, ::-1, ::-1])
    np.testing.assert_array_equal(fb, b[::-1, ::-1])
    np.testing.assert_array_equal(fm, m[::-1, ::-1])
    assert fm.flags.c_contiguous and fa.flags.c_contiguous


def test_named_sequences_of_the_kitti_360_layout_load_and_score(tmp_path):
    from agrnav.training.evaluate import evaluate_prediction_files

    name = "2013_05_28_drive_0000_sync"
    assert sk.sequence_name(name) == name
    for bad in ("8", "..", "a/b", "", "x" * 129):
        with pytest.raises(BadArgumentError, match="sequence"):
            sk.sequence_name(bad)
    rng = np.random.default_rng(0)
    vdir = tmp_path / "sequences" / name / "voxels"
    grid = rng.random(SHAPE) < 0.2
    label = np.where(rng.random(SHAPE) < 0.3, 40, 0).astype(np.uint16)  # raw 40 = road
    sk.write_frame(vdir, 0, grid, label=label, invalid=np.zeros(SHAPE, bool))
    ds = sk.SemanticKittiDataset(tmp_path, sequences=[name], shape=SHAPE)
    assert ds.frames == [(name, "000000")]
    sk.write_prediction(tmp_path / "pred", name, 0, sk.raw_to_completion(label))
    r = evaluate_prediction_files(tmp_path, tmp_path / "pred", sequences=[name], shape=SHAPE)
    assert r["sequences"] == [name] and r["metrics"]["iou"] == 1.0
