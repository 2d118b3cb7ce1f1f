"""Checks a LeRobot v3.0 dataset written by `duplo-batch dataset --format lerobot` with
pyarrow, pandas, Hugging Face `datasets` and (for videos) PyAV, independently of the writer:

- meta/info.json has exactly the v3.0 keys, codebase_version v3.0, an integer fps, the
  default features (timestamp, frame_index, episode_index, index, task_index);
- every file the templates name for an episode exists (data, videos);
- the data files' Arrow schema matches the features (dtype, shape), their `huggingface`
  metadata decodes to the `datasets.Features` the features imply, and `datasets` loads them
  with images as PIL images of the feature's shape;
- totals match, episodes' index ranges are contiguous and in order, frame_index counts from
  0, timestamp = frame_index / fps, task indices name the episode's task in meta/tasks.parquet
  (read with pandas: the task text is the index);
- stats: per episode (meta/episodes stats/* columns) and for the dataset (meta/stats.json)
  against the data: min, max, mean, std, count exactly as numpy computes them; vector
  quantiles as LeRobot's 5000-bin histogram gives them; image stats per channel over every
  pixel of every frame (colour / 255, depth in mm), quantiles the inverted CDF; the dataset's
  stats are the episodes' aggregated (count-weighted mean, pooled variance, min/max, quantile
  envelope);
- action[t] = the next frame's arm joints (the last frame its own), gripper command 0 or 1;
- videos: each MP4 decodes (PyAV) to the episodes' frames in order, of the feature's size,
  frame n at n / fps, the episodes' from/to timestamps back to back.

Usage: lerobot_check.py ROOT [--expect-episodes N] [--expect-video] [--expect-depth]
Prints a JSON summary; any failed check raises (non-zero exit, the reason on stderr).
"""

import argparse
import io
import json
import sys
from pathlib import Path

import datasets
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from PIL import Image

INFO_KEYS = {
    "codebase_version", "robot_type", "total_episodes", "total_frames", "total_tasks",
    "chunks_size", "data_files_size_in_mb", "video_files_size_in_mb", "fps", "splits",
    "data_path", "video_path", "features",
}
DEFAULT_FEATURES = {
    "timestamp": "float32", "frame_index": "int64", "episode_index": "int64",
    "index": "int64", "task_index": "int64",
}
QUANTILES = [(0.01, "q01"), (0.10, "q10"), (0.50, "q50"), (0.90, "q90"), (0.99, "q99")]


def fail(msg):
    raise AssertionError(msg)


def check(cond, msg):
    if not cond:
        fail(msg)


def close(a, b, what, rtol=1e-5, atol=1e-6):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    check(a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}")
    check(np.allclose(a, b, rtol=rtol, atol=atol), f"{what}: {a.ravel()[:8]} != {b.ravel()[:8]}")


def hf_features(features):
    """The datasets.Features LeRobot derives from info.json's features."""
    out = {}
    for key, ft in features.items():
        if ft["dtype"] == "video":
            continue
        if ft["dtype"] == "image":
            out[key] = datasets.Image()
        elif list(ft["shape"]) == [1]:
            out[key] = datasets.Value(ft["dtype"])
        else:
            out[key] = datasets.Sequence(length=ft["shape"][0], feature=datasets.Value(ft["dtype"]))
    return datasets.Features(out)


def arrow_matches(field, ft):
    t = field.type
    if ft["dtype"] == "image":
        return pa.types.is_struct(t) and {t.field(i).name for i in range(t.num_fields)} == {"bytes", "path"}
    if list(ft["shape"]) == [1]:
        return t == pa.from_numpy_dtype(np.dtype(ft["dtype"]))
    return (pa.types.is_fixed_size_list(t) and t.list_size == ft["shape"][0]
            and t.value_type == pa.from_numpy_dtype(np.dtype(ft["dtype"])))


def histogram_quantiles(values):
    """LeRobot's RunningQuantileStats quantiles of one batch, per column."""
    out = {name: [] for _, name in QUANTILES}
    for col in values.T.astype(np.float64):
        lo, hi = col.min() - 1e-10, col.max() + 1e-10
        edges = np.linspace(lo, hi, 5001)
        hist, _ = np.histogram(col, bins=edges)
        cum = np.cumsum(hist)
        for q, name in QUANTILES:
            target = q * len(col)
            idx = int(np.searchsorted(cum, target))
            if idx == 0:
                v = edges[0]
            elif idx >= len(cum):
                v = edges[-1]
            else:
                before, inside = cum[idx - 1], cum[idx] - cum[idx - 1]
                v = edges[idx] if inside == 0 else edges[idx] + (target - before) / inside * (edges[idx + 1] - edges[idx])
            out[name].append(v)
    return {k: np.array(v) for k, v in out.items()}


def vector_stats(values):
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 1:
        values = values[:, None]
    s = {"min": values.min(0), "max": values.max(0), "mean": values.mean(0), "std": values.std(0),
         "count": np.array([len(values)])}
    if len(values) < 2:
        s.update({name: s["mean"] for _, name in QUANTILES})
    else:
        s.update(histogram_quantiles(values))
    return s


def image_stats(frames, scale):
    """frames: (n, h, w, c) raw integer values; per channel over every pixel, from bincounts
    (exact, and without a float copy of every pixel)."""
    n, c = len(frames), frames.shape[-1]
    per = {k: [] for k in ["min", "max", "mean", "std"] + [name for _, name in QUANTILES]}
    for ch in range(c):
        counts = np.bincount(frames[..., ch].ravel().astype(np.int64))
        values = np.arange(len(counts), dtype=np.float64) / scale
        total = counts.sum()
        nz = np.nonzero(counts)[0]
        mean = (values * counts).sum() / total
        per["min"].append(values[nz[0]])
        per["max"].append(values[nz[-1]])
        per["mean"].append(mean)
        per["std"].append(np.sqrt(max(((values - mean) ** 2 * counts).sum() / total, 0.0)))
        cum = np.cumsum(counts)
        for q, name in QUANTILES:
            # The inverted CDF: the smallest value whose cumulative count reaches q * total.
            per[name].append(values[int(np.searchsorted(cum, q * total, side="left"))])
    out = {k: np.array(v).reshape(-1, 1, 1) for k, v in per.items()}
    out["count"] = np.array([n])
    return out


def compare_stats(got, want, what, quantile_tol):
    for k in ["min", "max", "mean", "std", "count"] + [n for _, n in QUANTILES]:
        check(k in got, f"{what}: no {k}")
        tol = quantile_tol if k.startswith("q") else 1e-6
        close(got[k], want[k], f"{what} {k}", rtol=1e-5, atol=tol)


def aggregate(parts):
    counts = np.array([p["count"][0] for p in parts], dtype=np.float64)
    total = counts.sum()
    shape = np.asarray(parts[0]["mean"]).shape
    w = counts.reshape((-1,) + (1,) * len(shape))
    means = np.stack([np.asarray(p["mean"]) for p in parts])
    var = np.stack([np.asarray(p["std"]) ** 2 for p in parts])
    mean = (means * w).sum(0) / total
    out = {"min": np.min([p["min"] for p in parts], 0), "max": np.max([p["max"] for p in parts], 0),
           "mean": mean, "std": np.sqrt(((var + (means - mean) ** 2) * w).sum(0) / total),
           "count": np.array([int(total)])}
    for q, name in QUANTILES:
        stack = np.stack([np.asarray(p[name]) for p in parts])
        out[name] = stack.min(0) if q <= 0.5 else stack.max(0)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("root")
    ap.add_argument("--expect-episodes", type=int)
    ap.add_argument("--expect-video", action="store_true")
    ap.add_argument("--expect-depth", action="store_true")
    a = ap.parse_args()
    root = Path(a.root)

    info = json.loads((root / "meta/info.json").read_text())
    check(set(info) == INFO_KEYS, f"info.json keys {sorted(set(info) ^ INFO_KEYS)} differ from v3.0's")
    check(info["codebase_version"] == "v3.0", "codebase_version")
    check(isinstance(info["fps"], int) and info["fps"] > 0, "fps is a positive integer")
    fps = info["fps"]
    features = info["features"]
    for k, dt in DEFAULT_FEATURES.items():
        check(features.get(k, {}).get("dtype") == dt and features[k]["shape"] == [1], f"default feature {k}")
    for k in ["observation.state", "action", "observation.images.color"]:
        check(k in features, f"feature {k}")
    check(features["observation.state"]["shape"] == [len(features["observation.state"]["names"])], "state names")
    video_keys = [k for k, f in features.items() if f["dtype"] == "video"]
    image_keys = [k for k, f in features.items() if f["dtype"] == "image"]
    check(bool(video_keys) == a.expect_video, f"video keys {video_keys}")
    check(("observation.images.depth" in features) == a.expect_depth, "depth feature")
    if video_keys:
        check(info["video_path"] == "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4", "video_path")
    else:
        check(info["video_path"] is None, "video_path is null without videos")
    check(info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet", "data_path")

    # Episodes.
    ep_files = sorted((root / "meta/episodes").glob("*/*.parquet"))
    check(ep_files, "meta/episodes has a parquet file")
    eps = pa.concat_tables([pq.read_table(p) for p in ep_files]).to_pylist()
    n_eps = info["total_episodes"]
    check(len(eps) == n_eps, f"{len(eps)} episodes listed, total_episodes {n_eps}")
    if a.expect_episodes is not None:
        check(n_eps == a.expect_episodes, f"{n_eps} episodes, expected {a.expect_episodes}")
    check(info["splits"] == {"train": f"0:{n_eps}"}, "splits")
    check([e["episode_index"] for e in eps] == list(range(n_eps)), "episode_index 0..N-1 in order")
    start = 0
    for e in eps:
        check(e["dataset_from_index"] == start, f"episode {e['episode_index']} starts at {start}")
        check(e["dataset_to_index"] - e["dataset_from_index"] == e["length"] > 0, "length = to - from > 0")
        start = e["dataset_to_index"]
        p = root / info["data_path"].format(chunk_index=e["data/chunk_index"], file_index=e["data/file_index"])
        check(p.is_file(), f"data file {p}")
        for vk in video_keys:
            vp = root / info["video_path"].format(video_key=vk, chunk_index=e[f"videos/{vk}/chunk_index"],
                                                  file_index=e[f"videos/{vk}/file_index"])
            check(vp.is_file(), f"video file {vp}")
    check(start == info["total_frames"], f"episodes cover {start} frames, total_frames {info['total_frames']}")

    # Tasks (pandas, as LeRobot reads them).
    tasks = pd.read_parquet(root / "meta/tasks.parquet")
    check(list(tasks["task_index"]) == list(range(len(tasks))), "task_index 0..T-1")
    check(len(tasks) == info["total_tasks"], "total_tasks")
    check(all(isinstance(t, str) for t in tasks.index), "tasks are the index")

    # Data: schema, metadata, content.
    data_files = sorted((root / "data").glob("*/*.parquet"))
    expected_hf = hf_features(features)
    columns = [k for k, f in features.items() if f["dtype"] != "video"]
    for p in data_files:
        schema = pq.read_schema(p)
        check(schema.names == columns, f"{p.name}: columns {schema.names} != {columns}")
        for k in columns:
            check(arrow_matches(schema.field(k), features[k]), f"{p.name}: {k} is {schema.field(k).type}")
        meta = json.loads(schema.metadata[b"huggingface"])
        check(datasets.Features.from_dict(meta["info"]["features"]) == expected_hf,
              f"{p.name}: huggingface metadata features differ from info.json's")
    table = pa.concat_tables([pq.read_table(p) for p in data_files])
    check(table.num_rows == info["total_frames"], "rows = total_frames")
    col = lambda k: np.array(table.column(k).to_pylist())
    index, ep_idx, frame_idx, ts, task_idx = (col(k) for k in ["index", "episode_index", "frame_index", "timestamp", "task_index"])
    check((index == np.arange(len(index))).all(), "index is 0..total-1 in order")
    state, action = col("observation.state"), col("action")
    check(np.isfinite(state).all() and np.isfinite(action).all(), "state and action are finite")
    rows_of = {}
    for e in eps:
        sl = slice(e["dataset_from_index"], e["dataset_to_index"])
        rows_of[e["episode_index"]] = sl
        n = e["length"]
        check((ep_idx[sl] == e["episode_index"]).all(), "episode_index rows contiguous")
        check((frame_idx[sl] == np.arange(n)).all(), "frame_index counts from 0")
        close(ts[sl], (np.arange(n) / fps).astype(np.float32), "timestamp = frame_index / fps", atol=1e-6)
        check(len(e["tasks"]) == 1 and (task_idx[sl] == tasks.loc[e["tasks"][0], "task_index"]).all(),
              "task_index names the episode's task")
        s, act = state[sl], action[sl]
        close(act[:-1, :-1], s[1:, :-1], "action = next frame's arm joints", atol=0)
        close(act[-1, :-1], s[-1, :-1], "last action = own arm joints", atol=0)
        check(set(np.unique(act[:, -1])) <= {0.0, 1.0}, "gripper command is 0 or 1")

    # Datasets: load, decode images.
    ds = datasets.load_dataset("parquet", data_files=[str(p) for p in data_files], split="train")
    check(ds.features == expected_hf, f"datasets features {ds.features} != {expected_hf}")
    check(len(ds) == info["total_frames"], "datasets rows")
    for k in image_keys:
        h, w, c = features[k]["shape"]
        for i in sorted({0, len(ds) - 1}):
            img = ds[i][k]
            check(isinstance(img, Image.Image), f"{k} decodes to a PIL image")
            check(img.size == (w, h), f"{k} is {img.size}, feature {w}x{h}")
            check(np.asarray(img).ndim == (3 if c == 3 else 2), f"{k} channels")

    # Stats.
    stats = json.loads((root / "meta/stats.json").read_text())
    ep_cols = pa.concat_tables([pq.read_table(p) for p in ep_files])
    decoded = {}
    for k in image_keys:
        is_depth = features[k].get("info", {}).get("is_depth_map", False)
        arr = [np.asarray(Image.open(io.BytesIO(b["bytes"]))) for b in table.column(k).to_pylist()]
        arr = np.stack([x[..., None] if x.ndim == 2 else x for x in arr])
        decoded[k] = (arr, 1.0 if is_depth else 255.0)
    if video_keys:
        import av
        for vk in video_keys:
            arr = []
            for p in sorted({(e[f"videos/{vk}/chunk_index"], e[f"videos/{vk}/file_index"]) for e in eps}):
                arr += decode_video(root / info["video_path"].format(video_key=vk, chunk_index=p[0], file_index=p[1]), fps)
            decoded[vk] = (np.stack(arr), 255.0)
    for k, ft in features.items():
        check(k in stats, f"stats.json has {k}")
        parts = []
        for e in eps:
            sl = rows_of[e["episode_index"]]
            if k in decoded:
                frames, scale = decoded[k]
                want = image_stats(frames[sl], scale)
                qtol = 1e-6 if ft["dtype"] == "image" else 1.0
            else:
                want = vector_stats(col(k)[sl])
                qtol = 1e-6
            got = {s: np.array(ep_cols.column(f"stats/{k}/{s}")[e["episode_index"]].as_py())
                   for s in ["min", "max", "mean", "std", "count"] + [n for _, n in QUANTILES]}
            if ft["dtype"] == "video":
                # Decoded video is lossy: the writer's stats are of the frames it encoded.
                check(got["count"][0] == e["length"], f"{k} episode count")
                check(np.asarray(got["mean"]).shape == (3, 1, 1), f"{k} stats shape")
                close(got["mean"], want["mean"], f"{k} episode {e['episode_index']} mean (decoded)", atol=0.03)
            else:
                compare_stats(got, want, f"{k} episode {e['episode_index']}", qtol)
            parts.append({s: np.asarray(v) for s, v in got.items()})
        compare_stats({s: np.asarray(v) for s, v in stats[k].items()}, aggregate(parts), f"{k} dataset", 1e-6)
        if k in decoded:
            check(np.asarray(stats[k]["mean"]).shape == (decoded[k][0].shape[-1], 1, 1), f"{k} stats shape (C,1,1)")
        else:
            check(np.asarray(stats[k]["mean"]).shape == tuple(ft["shape"]), f"{k} stats shape {ft['shape']}")

    # Videos: episodes back to back.
    for vk in video_keys:
        h, w, _ = features[vk]["shape"]
        check(features[vk]["info"]["video.fps"] == fps, "video.fps")
        check(decoded[vk][0].shape[1:3] == (h, w), f"{vk} frames are {decoded[vk][0].shape[1:3]}")
        check(len(decoded[vk][0]) == info["total_frames"], f"{vk}: {len(decoded[vk][0])} frames decoded")
        ends = {}
        for e in eps:
            key = (e[f"videos/{vk}/chunk_index"], e[f"videos/{vk}/file_index"])
            frm, to = e[f"videos/{vk}/from_timestamp"], e[f"videos/{vk}/to_timestamp"]
            close(frm, ends.get(key, 0.0), f"{vk} episode {e['episode_index']} from_timestamp", atol=1e-9)
            close(to - frm, e["length"] / fps, f"{vk} episode duration", atol=1e-9)
            ends[key] = to

    print(json.dumps({"ok": True, "episodes": n_eps, "frames": info["total_frames"], "fps": fps,
                      "features": list(features), "data_files": len(data_files)}))


def decode_video(path, fps):
    import av
    frames = []
    with av.open(str(path)) as c:
        stream = c.streams.video[0]
        for i, f in enumerate(c.decode(stream)):
            t = float(f.pts * stream.time_base)
            check(abs(t - i / fps) < 1e-4, f"{path.name}: frame {i} at {t} s, expected {i / fps}")
            frames.append(f.to_ndarray(format="rgb24"))
    return frames


if __name__ == "__main__":
    try:
        main()
    except AssertionError as e:
        print(f"lerobot_check: {e}", file=sys.stderr)
        sys.exit(1)
