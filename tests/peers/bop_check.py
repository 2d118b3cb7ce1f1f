"""Reads a BOP dataset (argv[1]) back with the BOP toolkit's own reader, bop_toolkit_lib.inout
(../shared/external/bop-toolkit, MIT), checks it against itself and prints what it measured as
JSON (tests/dataset_bop.rs asserts the numbers):

- models: load_ply's points, faces and normals; the toolkit's diameter and extents of the
  points against models_info.json;
- scenes: every rgb/depth PNG the size of camera.json, depth uint16 (load_depth), the images
  of scene_camera.json, scene_gt.json and scene_gt_info.json the same, and cam_K as camera.json;
- each annotation: its mask and mask_visib PNGs 0/255 of the image's size, mask_visib inside
  mask, px_count_all/visib/valid the PNGs' pixel counts (valid: mask pixels with depth > 0),
  visib_fract = visib / all, bbox_visib the box of mask_visib; the model's vertices projected
  with cam_K, cam_R_m2c and cam_t_m2c: their box (clipped to the image) against the mask's box,
  bbox_obj against their unclipped box, and the share of the in-image projections that land on
  the mask (within a pixel); the share of mask_visib inside the projected box; and the share of
  mask_visib's depths within the model's depth range (mm, 10 mm margin).
"""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "external", "bop-toolkit"))
import numpy as np  # noqa: E402
from bop_toolkit_lib import inout, misc  # noqa: E402

root = sys.argv[1]
cam = inout.load_json(os.path.join(root, "camera.json"))
W, H = cam["width"], cam["height"]
K_cam = np.array([[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1]], float)

models_info = inout.load_json(os.path.join(root, "models", "models_info.json"), keys_to_int=True)
models = {}
report_models = {}
for obj_id, info in sorted(models_info.items()):
    m = inout.load_ply(os.path.join(root, "models", "obj_{:06d}.ply".format(obj_id)))
    models[obj_id] = m
    pts = m["pts"]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ext = [info["min_x"], info["min_y"], info["min_z"], info["size_x"], info["size_y"], info["size_z"]]
    normals = m.get("normals")
    report_models[obj_id] = {
        "pts": int(len(pts)),
        "faces": int(len(m.get("faces", []))),
        "unit_normals": bool(normals is not None and np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)),
        "diameter": info["diameter"],
        "diameter_err": abs(misc.calc_pts_diameter(pts) - info["diameter"]),
        "extent_err": float(np.max(np.abs(np.array(ext) - np.concatenate([lo, hi - lo])))),
        "symmetries": len(info.get("symmetries_discrete", [])),
    }


def mask_bbox(mask):
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]


def binary(path):
    im = inout.load_im(path)
    ok = im.shape == (H, W) and im.dtype == np.uint8 and set(np.unique(im)) <= {0, 255}
    return im > 0, ok


scenes = []
g = {
    "count": 0, "in_view": 0, "bad_mask_png": 0, "visib_outside_mask_px": 0, "count_mismatches": 0,
    "max_visib_fract_err": 0.0, "bbox_visib_mismatches": 0, "max_bbox_err_px": 0,
    "max_bbox_obj_err_px": 0, "min_vertex_on_mask": 1.0, "min_visib_in_projection": 1.0,
    "min_depth_agreement": 1.0, "visib_px": 0,
}
for split in sorted(d for d in os.listdir(root) if d.startswith("train")):
    for scene in sorted(os.listdir(os.path.join(root, split))):
        sdir = os.path.join(root, split, scene)
        scene_camera = inout.load_scene_camera(os.path.join(sdir, "scene_camera.json"))
        scene_gt = inout.load_scene_gt(os.path.join(sdir, "scene_gt.json"))
        scene_gt_info = inout.load_json(os.path.join(sdir, "scene_gt_info.json"), keys_to_int=True)
        quality = inout.load_json(os.path.join(sdir, "scene_gt_quality.json"), keys_to_int=True)
        s = {
            "split": split, "scene_id": int(scene), "im_ids": sorted(scene_camera),
            "same_ids": sorted(scene_camera) == sorted(scene_gt) == sorted(scene_gt_info) == sorted(quality),
            "size_mismatches": 0, "depth_not_uint16": 0, "k_mismatches": 0, "depth_scale": [], "gts": 0,
            "label_sources": sorted({q["label_source"] for qs in quality.values() for q in qs}),
        }
        for im_id in sorted(scene_camera):
            c = scene_camera[im_id]
            s["depth_scale"] = sorted(set(s["depth_scale"]) | {c["depth_scale"]})
            if not np.allclose(c["cam_K"], K_cam):
                s["k_mismatches"] += 1
            rgb = inout.load_im(os.path.join(sdir, "rgb", "{:06d}.png".format(im_id)))
            depth_raw = inout.iio.imread(os.path.join(sdir, "depth", "{:06d}.png".format(im_id)))
            depth = inout.load_depth(os.path.join(sdir, "depth", "{:06d}.png".format(im_id))) * c["depth_scale"]
            if rgb.shape != (H, W, 3) or depth.shape != (H, W):
                s["size_mismatches"] += 1
            if depth_raw.dtype != np.uint16:
                s["depth_not_uint16"] += 1
            K = c["cam_K"]
            for gt_id, (gt, info) in enumerate(zip(scene_gt[im_id], scene_gt_info[im_id])):
                g["count"] += 1
                s["gts"] += 1
                name = "{:06d}_{:06d}.png".format(im_id, gt_id)
                mask, ok1 = binary(os.path.join(sdir, "mask", name))
                visib, ok2 = binary(os.path.join(sdir, "mask_visib", name))
                if not (ok1 and ok2):
                    g["bad_mask_png"] += 1
                    continue
                g["visib_outside_mask_px"] += int(np.sum(visib & ~mask))
                n_all, n_vis = int(mask.sum()), int(visib.sum())
                n_valid = int(np.sum(mask & (depth > 0)))
                if (n_all, n_vis, n_valid) != (info["px_count_all"], info["px_count_visib"], info["px_count_valid"]):
                    g["count_mismatches"] += 1
                fract = n_vis / n_all if n_all else 0.0
                g["max_visib_fract_err"] = max(g["max_visib_fract_err"], abs(fract - info["visib_fract"]))
                if (mask_bbox(visib) or [-1, -1, -1, -1]) != list(info["bbox_visib"]):
                    g["bbox_visib_mismatches"] += 1
                g["visib_px"] += n_vis

                # The model's vertices in the camera and the image.
                pts = models[gt["obj_id"]]["pts"]
                p_cam = gt["cam_R_m2c"] @ pts.T + gt["cam_t_m2c"]
                uv = (K @ p_cam)[:2] / p_cam[2]
                u, v = uv
                bbox_obj = [u.min(), v.min(), u.max() - u.min(), v.max() - v.min()]
                g["max_bbox_obj_err_px"] = max(
                    g["max_bbox_obj_err_px"], float(np.max(np.abs(np.array(bbox_obj) - info["bbox_obj"]))))
                box = mask_bbox(mask)
                if box is None:
                    continue
                g["in_view"] += 1
                cu, cv = np.clip(u, 0, W - 1), np.clip(v, 0, H - 1)
                proj = [cu.min(), cv.min(), cu.max(), cv.max()]
                mbox = [box[0], box[1], box[0] + box[2] - 1, box[1] + box[3] - 1]
                g["max_bbox_err_px"] = max(g["max_bbox_err_px"], float(np.max(np.abs(np.array(proj) - mbox))))
                inside = (u >= 0) & (u <= W - 1) & (v >= 0) & (v <= H - 1)
                if inside.any():
                    padded = np.pad(mask, 1)
                    grown = np.zeros_like(mask)
                    for dy in (0, 1, 2):
                        for dx in (0, 1, 2):
                            grown |= padded[dy:dy + H, dx:dx + W]
                    iu, iv = np.rint(u[inside]).astype(int), np.rint(v[inside]).astype(int)
                    on = float(np.mean(grown[iv, iu]))
                    g["min_vertex_on_mask"] = min(g["min_vertex_on_mask"], on)
                if n_vis:
                    ys, xs = np.nonzero(visib)
                    in_proj = (xs >= proj[0] - 1) & (xs <= proj[2] + 1) & (ys >= proj[1] - 1) & (ys <= proj[3] + 1)
                    g["min_visib_in_projection"] = min(g["min_visib_in_projection"], float(np.mean(in_proj)))
                    d = depth[ys, xs]
                    d = d[d > 0]
                    if len(d):
                        lo, hi = p_cam[2].min() - 10.0, p_cam[2].max() + 10.0
                        agree = float(np.mean((d >= lo) & (d <= hi)))
                        g["min_depth_agreement"] = min(g["min_depth_agreement"], agree)
        scenes.append(s)

print(json.dumps({"camera": cam, "models": report_models, "scenes": scenes, "gt": g}))
