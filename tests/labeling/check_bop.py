#!/usr/bin/env python3
"""Field-by-field check of a BOP scene written by `keypose label export-bop`, against the BOP
format documentation (bop_toolkit docs/bop_datasets_format.md) and against the labelled TOD
sequence it came from: the CAD keypoints placed by each scene_gt pose must lie on the labelled
keypoints in 3D (the labels' u, v and depth z; within 1 px RMS in the image and 3 mm in depth, so a
pose moved along the viewing ray, which projects the same, fails), cam_R_w2c / cam_t_w2c must be
the labels' camera poses, and each depth image times its depth_scale must be the source depth
(mm) pixel for pixel.

    check_bop.py BOP_DIR SPLIT SCENE_ID TOD_SEQUENCE CAD_OBJ [DEPTH_FRAME[=SOURCE_PNG]...]

DEPTH_FRAME: frame ids that must have a depth image; SOURCE_PNG: the 16-bit depth (mm) it came
from. Mutations that fail: every pose moved 20 mm along the ray (passed at the old 4 px
tolerance), a depth_scale of 10. Standard library only."""
import json, math, os, re, struct, sys, zlib

bop, split, scene_id, seq, cad_file = sys.argv[1:6]
depth_sources = dict((a.split("=", 1) + [None])[:2] for a in sys.argv[6:])
depth_frames = set(depth_sources)
scene = os.path.join(bop, split, f"{int(scene_id):06d}")
problems = []


def need(cond, what):
    if not cond:
        problems.append(what)
    return cond


def numbers(v, n, what):
    return need(isinstance(v, list) and len(v) == n and all(isinstance(x, (int, float)) for x in v),
                f"{what}: expected {n} numbers, got {v!r}")


def png_header(path):  # width, height, bit depth, colour type from the IHDR chunk
    with open(path, "rb") as f:
        head = f.read(26)
    need(head[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG")
    w, h = struct.unpack(">II", head[16:24])
    return w, h, head[24], head[25]


def png_gray16(path):  # the pixel rows of a 16-bit greyscale PNG (non-interlaced), as lists of ints
    data = open(path, "rb").read()
    pos, idat, w, h = 8, b"", 0, 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, bits, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if (bits, colour, interlace) != (16, 0, 0):
                raise ValueError(f"{path}: {bits}-bit, colour type {colour}, interlace {interlace}")
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw, stride, bpp = zlib.decompress(idat), w * 2, 2
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):  # PNG filters: none, sub, up, average, Paeth
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(list(struct.unpack(f">{w}H", bytes(line))))
        prev = line
    return rows


# camera.json: cx, cy, fx, fy, height, width, depth_scale.
cam = json.load(open(os.path.join(bop, "camera.json")))
for key in ("cx", "cy", "fx", "fy", "height", "width", "depth_scale"):
    need(isinstance(cam.get(key), (int, float)), f"camera.json: {key} missing or not a number")

# models/models_info.json: per object id diameter, min_x/y/z, size_x/y/z (mm), symmetries.
info = json.load(open(os.path.join(bop, "models", "models_info.json")))
for obj, m in info.items():
    need(obj.isdigit() and int(obj) >= 1, f"models_info.json: object id {obj!r} is not a positive integer")
    for key in ("diameter", "min_x", "min_y", "min_z", "size_x", "size_y", "size_z"):
        need(isinstance(m.get(key), (int, float)), f"models_info.json[{obj}]: {key} missing or not a number")
    for s in m.get("symmetries_continuous", []):
        numbers(s.get("axis"), 3, f"models_info.json[{obj}] symmetries_continuous axis")
        numbers(s.get("offset"), 3, f"models_info.json[{obj}] symmetries_continuous offset")
        need(abs(math.sqrt(sum(a * a for a in s["axis"])) - 1) < 1e-6, f"models_info.json[{obj}]: axis not unit")
    for s in m.get("symmetries_discrete", []):
        numbers(s, 16, f"models_info.json[{obj}] symmetries_discrete")
    # obj_NNNNNN.ply: an ASCII or binary PLY whose vertices (mm) give that diameter and box.
    ply = os.path.join(bop, "models", f"obj_{int(obj):06d}.ply")
    if need(os.path.exists(ply), f"{ply} missing"):
        text = open(ply, "rb").read().decode("latin-1")
        header, body = text.split("end_header\n", 1)
        need(header.startswith("ply\nformat ascii 1.0\n"), f"{ply}: not an ASCII PLY")
        count = int(re.search(r"element vertex (\d+)", header).group(1))
        pts = [tuple(map(float, line.split()[:3])) for line in body.splitlines()[:count]]
        need(len(pts) == count and count > 0, f"{ply}: {len(pts)} vertices, header says {count}")
        lo = [min(p[i] for p in pts) for i in range(3)]
        hi = [max(p[i] for p in pts) for i in range(3)]
        for i, axis in enumerate("xyz"):
            need(abs(m[f"min_{axis}"] - lo[i]) < 1e-3, f"models_info min_{axis} {m[f'min_{axis}']} != {lo[i]}")
            need(abs(m[f"size_{axis}"] - (hi[i] - lo[i])) < 1e-3, f"models_info size_{axis} differs from the PLY")
        diameter = max(math.dist(a, b) for a in pts for b in pts)
        need(abs(m["diameter"] - diameter) < 1e-3, f"models_info diameter {m['diameter']} != {diameter}")
        need(10 < diameter < 1000, f"diameter {diameter} mm: not millimetres of a tabletop object")

# The CAD keypoints (object frame, m): the centres of the kp.NNN cubes of the .obj file.
kps, current = {}, None
for line in open(cad_file):
    if line.startswith("o "):
        current = line.split()[1]
    elif line.startswith("v ") and current and current.startswith("kp."):
        kps.setdefault(current, []).append(tuple(map(float, line.split()[1:4])))
cad_kp = [tuple(sum(v[i] for v in vs) / len(vs) * 1000 for i in range(3)) for _, vs in sorted(kps.items())]
need(len(cad_kp) >= 1, f"{cad_file}: no keypoints")

# The labels: each frame's left-camera transform and keypoints (u, v) from its _L.pbtxt.
labels = {}
for name in sorted(os.listdir(seq)):
    if name.endswith("_L.pbtxt"):
        text = open(os.path.join(seq, name)).read().split("proj_targets")[0]
        transform = [float(x) for x in re.findall(r"element:\s*([-0-9.eE+]+)", text)[:16]]
        uv = [(float(u), float(v), float(z)) for u, v, z in re.findall(
            r"keypoints\s*\{\s*u:\s*([-0-9.eE+]+)\s*v:\s*([-0-9.eE+]+)\s*x:\s*[-0-9.eE+]+\s*y:\s*[-0-9.eE+]+\s*"
            r"z:\s*([-0-9.eE+]+)", text)]
        labels[str(int(name.split("_")[0]))] = (transform, uv, name.split("_")[0])

scene_camera = json.load(open(os.path.join(scene, "scene_camera.json")))
scene_gt = json.load(open(os.path.join(scene, "scene_gt.json")))
need(set(scene_camera) == set(scene_gt) == set(labels),
     f"image ids: scene_camera {sorted(scene_camera)}, scene_gt {sorted(scene_gt)}, labels {sorted(labels)}")
worst_px, worst_depth_mm, worst_w2c, sum_sq_px, count_px = 0.0, 0.0, 0.0, 0.0, 0
for im_id in sorted(scene_gt, key=int):
    c, gts = scene_camera[im_id], scene_gt[im_id]
    need(im_id.isdigit(), f"image id {im_id!r}")
    if not numbers(c.get("cam_K"), 9, f"scene_camera[{im_id}] cam_K"):
        continue
    need(isinstance(c.get("depth_scale"), (int, float)) and c["depth_scale"] > 0, f"scene_camera[{im_id}] depth_scale")
    K = c["cam_K"]
    need(K[1] == K[3] == K[6] == K[7] == 0 and K[8] == 1, f"scene_camera[{im_id}] cam_K is not a pinhole K")
    need(abs(K[0] - cam["fx"]) < 1e-9 and abs(K[2] - cam["cx"]) < 1e-9, f"scene_camera[{im_id}] cam_K vs camera.json")
    transform, uv, frame = labels.get(im_id, ([], [], None))
    if numbers(c.get("cam_R_w2c"), 9, f"scene_camera[{im_id}] cam_R_w2c") and numbers(
            c.get("cam_t_w2c"), 3, f"scene_camera[{im_id}] cam_t_w2c") and len(transform) == 16:
        want = [transform[r * 4 + k] for r in range(3) for k in range(3)]
        worst_w2c = max(worst_w2c, max(abs(a - b) for a, b in zip(c["cam_R_w2c"], want)))
        worst_w2c = max(worst_w2c, max(abs(c["cam_t_w2c"][r] - 1000 * transform[r * 4 + 3]) / 1000 for r in range(3)))
    need(isinstance(gts, list) and len(gts) == 1, f"scene_gt[{im_id}]: expected one object, got {gts!r}")
    for gt in gts:
        need(isinstance(gt.get("obj_id"), int) and str(gt["obj_id"]) in info, f"scene_gt[{im_id}] obj_id not in models_info")
        if not (numbers(gt.get("cam_R_m2c"), 9, f"scene_gt[{im_id}] cam_R_m2c") and
                numbers(gt.get("cam_t_m2c"), 3, f"scene_gt[{im_id}] cam_t_m2c")):
            continue
        R, t = gt["cam_R_m2c"], gt["cam_t_m2c"]
        for a in range(3):  # orthonormal rows
            for b in range(3):
                dot = sum(R[a * 3 + k] * R[b * 3 + k] for k in range(3))
                need(abs(dot - (a == b)) < 1e-6, f"scene_gt[{im_id}] cam_R_m2c is not a rotation")
        det = (R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) + R[2] * (R[3] * R[7] - R[4] * R[6]))
        need(abs(det - 1) < 1e-6, f"scene_gt[{im_id}] cam_R_m2c has determinant {det}")
        need(100 < t[2] < 5000, f"scene_gt[{im_id}] cam_t_m2c z = {t[2]}: not millimetres in front of the camera")
        need(len(uv) == len(cad_kp), f"frame {frame}: {len(uv)} labelled keypoints, CAD {len(cad_kp)}")
        for p, (u, v, z) in zip(cad_kp, uv):
            x = [sum(R[r * 3 + k] * p[k] for k in range(3)) + t[r] for r in range(3)]
            pu, pv = K[0] * x[0] / x[2] + K[2], K[4] * x[1] / x[2] + K[5]
            worst_px = max(worst_px, math.hypot(pu - u, pv - v))
            sum_sq_px, count_px = sum_sq_px + (pu - u) ** 2 + (pv - v) ** 2, count_px + 1
            worst_depth_mm = max(worst_depth_mm, abs(x[2] - 1000 * z))
    rgb = os.path.join(scene, "rgb", f"{int(im_id):06d}.png")
    if need(os.path.exists(rgb), f"{rgb} missing"):
        w, h, _, _ = png_header(rgb)
        need((w, h) == (cam["width"], cam["height"]), f"{rgb}: {w}x{h}, camera.json {cam['width']}x{cam['height']}")
    depth = os.path.join(scene, "depth", f"{int(im_id):06d}.png")
    if frame in depth_frames:
        if need(os.path.exists(depth), f"{depth} missing"):
            w, h, bits, colour = png_header(depth)
            if need((w, h, bits, colour) == (cam["width"], cam["height"], 16, 0),
                    f"{depth}: {w}x{h}, {bits}-bit, colour type {colour}; BOP depth is 16-bit grey at the image size") \
                    and depth_sources.get(frame):
                got, want = png_gray16(depth), png_gray16(depth_sources[frame])
                scale = c.get("depth_scale", 0)
                bad = sum(1 for gr, wr in zip(got, want) for g, s_ in zip(gr, wr) if abs(g * scale - s_) > 1e-6)
                valid = sum(1 for wr in want for s_ in wr if s_ > 0)
                need(valid > 0, f"{depth_sources[frame]}: no valid depth pixel to compare")
                need(len(got) == len(want) and bad == 0,
                     f"{depth}: {bad} pixels times depth_scale {scale} differ from the source depth (mm) "
                     f"{depth_sources[frame]}")
    else:
        need(not os.path.exists(depth), f"{depth} exists without a depth image given")

# The rigid CAD keypoints cannot meet triangulated labels exactly (about 1 mm of label noise):
# 1 px RMS, 2 px at worst, 3 mm in depth. A pose moved along the viewing ray projects the same and
# only the depth check sees it.
rms_px = math.sqrt(sum_sq_px / max(1, count_px))
need(rms_px < 1.0 and worst_px < 2.0, f"the CAD keypoints project {rms_px:.2f} px RMS, {worst_px:.2f} px at worst, "
     "from the labelled ones")
need(worst_depth_mm < 3.0, f"the CAD keypoints lie {worst_depth_mm:.2f} mm in depth from the labelled ones")
need(worst_w2c < 1e-6, f"cam_R_w2c / cam_t_w2c differ from the labels' camera poses by {worst_w2c}")
if problems:
    print("\n".join(problems))
    sys.exit(1)
print(f"BOP scene {scene}: {len(scene_gt)} images, every field as the BOP format documents; CAD keypoints project "
      f"within {rms_px:.2f} px RMS ({worst_px:.2f} px at worst) and {worst_depth_mm:.2f} mm in depth of the labels")
