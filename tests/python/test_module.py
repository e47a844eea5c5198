"""The keypose Python module (issue 39) against the command-line tool and independent arithmetic."""
import ast
import json
import os
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import keypose

RTOL = 1e-5  # the acceptance bound: the tool prints its JSON from the same doubles


def close(a, b, rtol=RTOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol)


@pytest.fixture(scope="module")
def pair(frame):
    seq = keypose.read_sequence(frame)
    left, right = seq.load_images(seq.frames[0])
    return left, right, seq.camera, seq


@pytest.fixture(scope="module")
def predictor(model, cad):
    return keypose.Predictor(model, cad=cad)


# --- devices, cameras, the dataset -------------------------------------------------------------


def test_devices_are_the_tools(run_cli):
    tool = json.loads(run_cli("devices", "--json"))
    mine = keypose.devices()
    assert [d.name for d in mine] == [d["name"] for d in tool["devices"]]
    assert [d.index for d in mine if d.chosen] == [tool["chosen"]]
    assert all(isinstance(d.memory_bytes, int) and d.memory_bytes > 0 for d in mine)


def test_camera_from_pbtxt_and_its_geometry(frame, run_cli):
    c = keypose.Camera.from_pbtxt(frame / "data_params.pbtxt")
    tool = json.loads(run_cli("data", "inspect", "--json", frame))["sequences"][0]["camera"]
    for k in ("fx", "fy", "cx", "cy", "baseline", "resx", "resy"):
        assert getattr(c, k) == pytest.approx(tool[k], rel=1e-12), k
    # UVD -> XYZ as the paper's Q matrix: X = (u - cx) b / d, Y = (v - cy) b / d, Z = fx b / d.
    uvd = np.array([[400.0, 300.0, 40.0], [900.0, 100.0, 12.5]])
    xyz = c.uvd_to_xyz(uvd)
    b, d = c.baseline, uvd[:, 2]
    close(xyz, np.stack([(uvd[:, 0] - c.cx) * b / d, (uvd[:, 1] - c.cy) * b / d, c.fx * b / d], axis=1), 1e-12)
    close(c.xyz_to_uvd(xyz), uvd, 1e-12)
    close(c.uvd_to_xyz(uvd[0]), xyz[0], 1e-12)  # one point as (3,)
    assert c.disparity(xyz[0, 2]) == pytest.approx(uvd[0, 2], rel=1e-12)
    made = keypose.Camera(fx=c.fx, fy=c.fy, cx=c.cx, cy=c.cy, baseline=c.baseline, resx=c.resx, resy=c.resy)
    close(made.K, c.K, 0)
    with pytest.raises(ValueError, match="positive"):
        keypose.Camera(fx=0, fy=1, cx=0, cy=0, baseline=0.1, resx=10, resy=10)
    with pytest.raises(ValueError, match="finite"):
        keypose.Camera(fx=1, fy=1, cx=float("nan"), cy=0, baseline=0.1, resx=10, resy=10)


def test_read_sequence_is_data_inspect(frame, run_cli):
    tool = json.loads(run_cli("data", "inspect", "--json", frame))["sequences"][0]
    seq = keypose.read_sequence(frame)
    assert (str(seq.path), seq.object, seq.name, seq.num_kp) == (tool["path"], tool["object"], tool["name"],
                                                                 tool["num_kp"])
    assert list(seq.resolution) == tool["resolution"] and len(seq) == len(tool["frames"]) == 3
    for f, t in zip(seq.frames, tool["frames"]):
        assert f.id == t["id"] and f.labelled and f.mirrored == t["mirrored"]
        assert len(f.proj_targets) == t["proj_targets"]
        kps = t["keypoints"]
        close(f.left.uvd, [k["uvd"] for k in kps], 1e-9)
        close(f.left.camera_xyz, [k["camera_xyz"] for k in kps], 1e-9)
        close(f.left.world_xyz, [k["world_xyz"] for k in kps], 1e-9)
        assert list(f.left.visible) == [k["visible"] for k in kps]
        assert f.left_image == frame / f"{f.id}_L.png" and f.right_image == frame / f"{f.id}_R.png"
        # The right view sees the same world points from the baseline's offset.
        close(f.right.world_xyz, f.left.world_xyz, 1e-6)
        left_to_right = f.right.world_to_camera @ np.linalg.inv(f.left.world_to_camera)
        close(left_to_right[:3, 3], [-seq.camera.baseline, 0, 0], 1e-6)
    left, right = seq.load_images(seq.frames[0])
    assert left.shape == (seq.camera.resy, seq.camera.resx, 3) and left.dtype == np.uint8
    assert right.shape == left.shape and not np.array_equal(left, right)


def test_read_dataset_tree_and_problems(sample, frame, tmp_path):
    d = keypose.read_dataset(sample)
    assert len(d.sequences) == 1 and d.frame_count == 3 and d.problems == []
    # A copy with one corrupt label file next to the good sequence: skipped, named in problems.
    bad = tmp_path / "tree" / "bottle_0" / "texture_9_pose_0"
    bad.mkdir(parents=True)
    for p in frame.iterdir():
        (bad / p.name).write_bytes(p.read_bytes())
    (bad / "000001_L.pbtxt").write_text("kp_target { not a field")
    d = keypose.read_dataset([sample, tmp_path / "tree"])
    assert len(d.sequences) == 1 and len(d.problems) == 1 and "000001_L.pbtxt" in d.problems[0]
    with pytest.raises(keypose.Error, match="000001_L.pbtxt"):
        keypose.read_sequence(bad)
    with pytest.raises(keypose.Error, match="no_such_folder"):
        keypose.read_sequence(tmp_path / "no_such_folder")


# --- prediction against `keypose predict` ------------------------------------------------------


def check_against_tool(p, t):
    close(p.uvd, [k["uvd"] for k in t["keypoints"]])
    close(p.xyz, [k["xyz"] for k in t["keypoints"]])
    close(p.uvd_model, [k["uvd_model_camera"] for k in t["keypoints"]])
    close(p.spread, [k["spread_px"] for k in t["keypoints"]])
    close(p.crop, t["crop"])
    close(p.pose, np.array(t["pose"]["object_to_camera"]).reshape(4, 4))
    assert p.pose_rms == pytest.approx(t["pose"]["rms_m"], rel=RTOL, abs=1e-9)
    assert p.mirror_averaged == t["mirror_averaged"]
    if "familiarity" in t:
        assert p.familiarity["features"] == pytest.approx(t["familiarity"]["features"], rel=RTOL)


@pytest.mark.parametrize("place", ["center", "box"])
def test_predict_equals_the_tool(predictor, pair, frame, model, cad, cli_json, place):
    left, right, camera, _ = pair
    given = {"center": (420.0, 440.0), "box": (380.0, 380.0, 80.0, 120.0)}[place]
    tool = cli_json("predict", "--model", model, "--left", frame / "000001_L.png", "--right",
                    frame / "000001_R.png", "--camera", frame / "data_params.pbtxt",
                    f"--{place}", ",".join(str(v) for v in given), "--cad", cad)
    p = predictor.predict(left, right, camera, **{place: given})
    assert p.found_center is None and p.score is None
    check_against_tool(p, tool)
    assert p.uvd.shape == (predictor.num_keypoints, 3) and p.pose.shape == (4, 4)


def test_densefusion_with_the_sequences_depth_equals_the_tool(densefusion_work, cli_json):
    # The RGB-D baseline: the frame's sensor depth through Sequence.load_depth and predict's
    # depth=, against `keypose predict --depth` on the same file; one frame of a batch alike.
    model = densefusion_work / "model"
    scan = sorted(p.parent for p in (densefusion_work / "corpus").rglob("data_params.pbtxt"))[0]
    seq = keypose.read_sequence(scan)
    f = seq.frames[1]
    depth = seq.load_depth(f)
    assert depth.dtype == np.float32 and depth.shape == (seq.camera.resy, seq.camera.resx)
    assert (depth >= 0).all() and (depth > 0).any()
    opaque = seq.load_depth(f, "opaque")
    assert not np.array_equal(depth, opaque), "the sensor's depth is not the opaque twin's"
    left, right = seq.load_images(f)
    center = tuple(f.left.uvd[:, :2].mean(axis=0))
    tool = cli_json("predict", "--model", model, "--left", f.left_image, "--right", f.right_image,
                    "--camera", scan / "data_params.pbtxt", "--center", f"{float(center[0])!r},{float(center[1])!r}",
                    "--depth", scan / f"{f.id}_Dt.exr")
    df = keypose.Predictor(model)
    assert df.network == "densefusion"
    p = df.predict(left, right, seq.camera, center, depth=depth)
    close(p.uvd, [k["uvd"] for k in tool["keypoints"]])
    close(p.xyz, [k["xyz"] for k in tool["keypoints"]])
    close(p.crop, tool["crop"])
    batch = df.predict_batch([left, left], [right, right], seq.camera, centers=[center, center],
                             depths=[opaque, depth])
    close(batch[1].xyz, p.xyz)
    assert not np.allclose(batch[0].xyz, p.xyz), "the opaque depth gave the sensor depth's keypoints"
    with pytest.raises(ValueError, match="needs the depth"):
        df.predict(left, right, seq.camera, center)
    with pytest.raises(ValueError, match="source: expected 'sensor' or 'opaque', got 'lidar'"):
        seq.load_depth(f, "lidar")
    (scan / f"{f.id}_Do.exr").rename(scan / "moved.exr")
    try:
        with pytest.raises(keypose.Error, match=f"{f.id}_Do.exr"):
            seq.load_depth(f, "opaque")
    finally:
        (scan / "moved.exr").rename(scan / f"{f.id}_Do.exr")


def test_batch_equals_one_by_one_and_the_tools_batch(predictor, model, cad, sample, cli_json):
    seq = keypose.read_sequence(sample / "bottle_0" / "texture_5_pose_0")
    images = [seq.load_images(f) for f in seq.frames]
    centers = [tuple(f.left.uvd[:, :2].mean(axis=0)) for f in seq.frames]
    batch = predictor.predict_batch([i[0] for i in images], [i[1] for i in images], seq.camera, centers=centers)
    assert len(batch) == 3
    for (left, right), c, b in zip(images, centers, batch):
        one = predictor.predict(left, right, seq.camera, center=c)
        close(b.uvd, one.uvd)
        close(b.xyz, one.xyz)
        close(b.pose, one.pose)
    tool = cli_json("predict", "--model", model, "--data", sample, "--cad", cad, "--quiet")
    assert len(tool) == len(batch)
    for b, t in zip(batch, tool):
        check_against_tool(b, t)
    # One camera per pair (here from a generator) is the same as one for all.
    per_pair = predictor.predict_batch([i[0] for i in images], [i[1] for i in images],
                                       (seq.camera for _ in images), centers=centers)
    close(per_pair[2].xyz, batch[2].xyz, 1e-6)


def test_layouts_and_rgb_give_the_same_keypoints(model, pair):
    left, right, camera, _ = pair
    bgr = keypose.Predictor(model)
    want = bgr.predict(left, right, camera, center=(420, 440)).xyz
    # Rows padded (a crop of a wider array: no copy), and a channel-reversed view (copied).
    wide_l = np.zeros((left.shape[0], left.shape[1] + 7, 3), np.uint8)
    wide_r = wide_l.copy()
    wide_l[:, : left.shape[1]] = left
    wide_r[:, : left.shape[1]] = right
    padded = bgr.predict(wide_l[:, : left.shape[1]], wide_r[:, : left.shape[1]], camera, center=(420, 440))
    close(padded.xyz, want, 1e-6)
    rgb = keypose.Predictor(model, rgb=True)
    close(rgb.predict(left[:, :, ::-1], right[:, :, ::-1], camera, center=(420, 440)).xyz, want, 1e-6)
    close(rgb.predict(np.ascontiguousarray(left[:, :, ::-1]), np.ascontiguousarray(right[:, :, ::-1]), camera,
                      center=(420, 440)).xyz, want, 1e-6)
    # The wrong order is not silently the same.
    assert not np.allclose(bgr.predict(left[:, :, ::-1], right[:, :, ::-1], camera, center=(420, 440)).xyz, want)


def test_two_threads_predict_at_once(model, pair):
    left, right, camera, _ = pair
    shared, second = keypose.Predictor(model), keypose.Predictor(model)
    centers = [(420.0 + 4 * i, 440.0 - 3 * i) for i in range(4)]
    want = [shared.predict(left, right, camera, center=c).xyz for c in centers]
    results, errors = {}, []

    def work(name, predictor):
        try:
            for i, c in enumerate(centers):
                results[(name, i)] = predictor.predict(left, right, camera, center=c).xyz
        except Exception as e:  # reported below; a thread's exception would otherwise vanish
            errors.append(e)

    threads = [threading.Thread(target=work, args=(n, p)) for n, p in
               (("a", shared), ("b", shared), ("c", second))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for name in "abc":
        for i in range(len(centers)):
            close(results[(name, i)], want[i], 1e-6)


def test_the_gil_is_free_while_the_device_works(model, pair):
    left, right, camera, _ = pair
    predictor = keypose.Predictor(model, check_familiarity=False)
    n = 32  # one call of many crops: long enough to see this thread run meanwhile
    calling, out = threading.Event(), {}

    def work():
        calling.set()
        try:
            out["result"] = predictor.predict_batch([left] * n, [right] * n, camera, centers=[(420.0, 440.0)] * n)
        except Exception as e:  # reported below
            out["error"] = e

    worker = threading.Thread(target=work)
    worker.start()
    calling.wait()
    start, ticks = time.monotonic(), 0
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    took = time.monotonic() - start
    assert "error" not in out, out["error"]
    assert len(out["result"]) == n
    if took < 0.1:
        pytest.skip(f"the call took {took * 1000:.0f} ms: too short to tell a held GIL from a released one")
    # Held through the call, the GIL would let this loop run once or twice; released, it runs every
    # few milliseconds (a busy 2-core machine: at worst every 20 ms).
    assert ticks >= 5, (ticks, took)


# --- bad input: clear exceptions, never a crash -------------------------------------------------


def test_bad_input_raises_clear_errors(predictor, model, cad, pair, tmp_path):
    left, right, camera, _ = pair
    with pytest.raises(TypeError, match=r"left: expected an HxWx3 uint8 image .* dtype float32"):
        predictor.predict(left.astype(np.float32), right, camera, center=(420, 440))
    with pytest.raises(ValueError, match=r"right: expected an HxWx3 uint8 image .* shape \(720, 1280\)"):
        predictor.predict(left, right[:, :, 0], camera, center=(420, 440))
    with pytest.raises(TypeError, match="left: .* got a list"):
        predictor.predict([1, 2, 3], right, camera, center=(420, 440))
    with pytest.raises(TypeError):
        predictor.predict(left, right, "data_params.pbtxt", center=(420, 440))
    with pytest.raises(ValueError, match="center: expected 2 numbers"):
        predictor.predict(left, right, camera, center=(420, 440, 1))
    with pytest.raises(ValueError, match="center: .* finite"):
        predictor.predict(left, right, camera, center=(float("nan"), 440))
    with pytest.raises(ValueError, match="not both"):
        predictor.predict(left, right, camera, center=(420, 440), box=(380, 380, 80, 120))
    with pytest.raises(keypose.Error, match="lies outside"):
        predictor.predict(left, right, camera, center=(5, 5))
    with pytest.raises(keypose.Error, match="lies outside"):  # once wrapped around onto the image
        predictor.predict(left, right, camera, center=(7.3e9, 440))
    with pytest.raises(keypose.Error, match=r"1280x720|size"):
        predictor.predict(left[:360, :640], right[:360, :640], camera, center=(320, 200))
    with pytest.raises(keypose.Error, match=r"no finder's head.*center=\(u, v\)"):
        predictor.predict(left, right, camera)
    with pytest.raises(ValueError, match="depth: .* stereo pair alone"):
        predictor.predict(left, right, camera, center=(420, 440), depth=np.ones(left.shape[:2], np.float32))
    with pytest.raises(ValueError, match="centers: expected 2 entries"):
        predictor.predict_batch([left, left], [right, right], camera, centers=[(420, 440)])
    with pytest.raises(keypose.Error, match="no_model_here"):
        keypose.Predictor(tmp_path / "no_model_here")
    with pytest.raises(keypose.Error, match="no-such-device"):
        keypose.Predictor(model, device="no-such-device")
    with pytest.raises(TypeError, match="device: expected an index"):
        keypose.Predictor(model, device=1.5)
    assert keypose.Predictor(model, device=0).device == keypose.devices()[0].name
    mug = cad.parent / "mug_0.obj"  # 3 keypoints; the model predicts the bottle's
    with pytest.raises(keypose.Error, match=r"mug_0.obj has 3 keypoints"):
        keypose.Predictor(model, cad=mug)
    # After all that the predictor still works.
    assert predictor.predict(left, right, camera, center=(420, 440)) is not None


# --- the package: stubs, an installed prefix, the example ---------------------------------------


def runtime_parameters(obj):
    """Parameter names (and '*') from pybind11's signature line, the first of the docstring."""
    line = obj.__doc__.splitlines()[0]
    inner, depth, parts, part = line[line.index("(") + 1: line.rindex(")")], 0, [], ""
    for ch in inner:  # split on the commas outside brackets
        depth += ch in "[(" and 1 or (ch in "])" and -1 or 0)
        if ch == "," and depth == 0:
            parts.append(part)
            part = ""
        else:
            part += ch
    parts.append(part)
    return [p.split(":")[0].split("=")[0].strip() for p in parts if p.strip()]


def stub_parameters(fn):
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args]
    if a.kwonlyargs:
        names += ["*"] + [x.arg for x in a.kwonlyargs]
    return names


def test_stub_matches_the_module(source_dir):
    stub = ast.parse((source_dir / "python/keypose/__init__.pyi").read_text())
    classes = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}
    functions = {n.name: n for n in stub.body if isinstance(n, ast.FunctionDef)}
    for name in keypose.__all__:
        obj = getattr(keypose, name)
        if isinstance(obj, type):
            assert name in classes, f"the stub has no class {name}"
            members = {n.name: n for n in classes[name].body if isinstance(n, ast.FunctionDef)}
            declared = {m for m in members if not m.startswith("_")}
            public = {m for m in vars(obj) if not m.startswith("_")}
            assert public <= declared, f"{name}: not in the stub: {sorted(public - declared)}"
            assert declared <= public, f"{name}: in the stub only: {sorted(declared - public)}"
            for m in sorted(declared | ({"__init__"} & set(members))):
                runtime = getattr(obj, m)
                if isinstance(runtime, property):
                    assert any(isinstance(d, ast.Name) and d.id == "property" for d in members[m].decorator_list), \
                        f"{name}.{m} is a read-only property in the module"
                    continue
                want = runtime_parameters(runtime)
                got = stub_parameters(members[m])
                assert got == want, f"{name}.{m}: the stub says {got}, the module {want}"
        elif callable(obj):
            assert name in functions, f"the stub has no function {name}"
            assert stub_parameters(functions[name]) == runtime_parameters(obj), name
    assert all(getattr(keypose, n).__doc__ for n in keypose.__all__ if callable(getattr(keypose, n)))


def test_imports_from_an_installed_prefix(build_dir, tmp_path):
    prefix = tmp_path / "prefix"
    r = subprocess.run(["cmake", "--install", str(build_dir), "--prefix", str(prefix), "--component", "python"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    site = prefix / "lib/python3/dist-packages"
    for f in ("keypose/__init__.py", "keypose/__init__.pyi", "keypose/py.typed"):
        assert (site / f).is_file(), f
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    r = subprocess.run([sys.executable, "-c", "import keypose; print(keypose.__file__); print(keypose.devices())"],
                       capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith(str(site)), r.stdout
    assert "keypose.Device" in r.stdout


@pytest.mark.parametrize("with_cv2", [True, False])
def test_example_predicts_the_sample_frame(source_dir, model, cad, frame, tmp_path, predictor, with_cv2):
    overlay = tmp_path / "overlay.png"
    example = source_dir / "examples/predict.py"
    code = ("import runpy, sys\n"
            + ("" if with_cv2 else "sys.modules['cv2'] = None\n")
            + f"sys.argv = [{str(example)!r}] + sys.argv[1:]\n"
            + f"runpy.run_path({str(example)!r}, run_name='__main__')\n")
    r = subprocess.run([sys.executable, "-c", code, str(model), "--cad", str(cad), "--overlay", str(overlay)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [l for l in r.stdout.splitlines() if l.strip().startswith(tuple(f"{k}:" for k in range(10)))]
    assert len(rows) == predictor.num_keypoints, r.stdout
    seq = keypose.read_sequence(frame)
    f = seq.frames[0]
    left, right = seq.load_images(f)
    want = predictor.predict(left, right, seq.camera, center=tuple(f.left.uvd[:, :2].mean(axis=0)))
    printed = np.array([[float(w) for w in l.split()[2:7:2]] for l in rows])  # u, v, disparity
    close(printed, want.uvd, 1e-3)
    assert overlay.exists() == with_cv2
    if with_cv2:
        import cv2
        drawn = cv2.imread(str(overlay))
        assert drawn.shape == left.shape and not np.array_equal(drawn, left)
    else:
        assert "nothing drawn" in r.stdout
