#!/usr/bin/env python3
"""Checks a LeRobot v3.0 data set folder (image features as PNG inside Parquet, no videos)
against what LeRobot (huggingface/lerobot, src/lerobot/datasets/*.py) and Rerun's importer
(re_lerobot datasetv3.rs) need to load it.  Usage: lerobot_check.py DIR.  Needs only pyarrow."""
import json
import math
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

DEFAULTS = {"timestamp": "float32", "frame_index": "int64", "episode_index": "int64",
            "index": "int64", "task_index": "int64"}  # utils/constants.py DEFAULT_FEATURES, shape [1]
# re_lerobot lib.rs `DType` (also video, language: out of scope here); others make Rerun reject info.json.
DTYPES = {"image", "bool", "float32", "float64", "int16", "int64", "string"}
ARROW = {"bool": pa.bool_(), "float32": pa.float32(), "float64": pa.float64(), "int16": pa.int16(),
         "int64": pa.int64(), "string": pa.string()}
IMAGE = pa.struct([("bytes", pa.binary()), ("path", pa.string())])  # datasets.Image(); Rerun: Binary
STATS = ("min", "max", "mean", "std", "count")  # compute_stats.py get_feature_stats
QUANTILES = ("q01", "q10", "q50", "q90", "q99")  # compute_stats.py DEFAULT_QUANTILES
EP_INTS = ("episode_index", "length", "data/chunk_index", "data/file_index", "dataset_from_index",
           "dataset_to_index", "meta/episodes/chunk_index", "meta/episodes/file_index")


class Bad(Exception):
    pass


def need(ok, where, rule):
    if not ok:
        raise Bad(f"{where}: {rule}")


def is_int(v):
    return isinstance(v, int) and not isinstance(v, bool)


def check_info(root):
    path = root / "meta/info.json"
    need(path.is_file(), path, "missing (io_utils.load_info)")
    info = json.loads(path.read_text())
    # utils.py DatasetInfo (+ __post_init__), re_lerobot LeRobotDatasetInfoV3 (serde, usize fields)
    for key in ("fps", "total_episodes", "total_frames", "total_tasks", "chunks_size",
                "data_files_size_in_mb", "video_files_size_in_mb"):
        need(is_int(info.get(key)) and info[key] > 0, path, f"'{key}' must be a positive integer, got {info.get(key)!r}"
             + (" (dataset_metadata._load_metadata skips a 0 count, then LeRobot asks the Hub)" if "total" in key else ""))
    need(info.get("codebase_version") == "v3.0", path, "codebase_version must be \"v3.0\" (utils.check_version_compatibility)")
    need(isinstance(info.get("robot_type"), (str, type(None))), path, "robot_type must be a string or null")
    need(info.get("splits") == {"train": f"0:{info['total_episodes']}"}, path,
         "splits must be {\"train\": \"0:<total_episodes>\"} (dataset_metadata.save_episode)")
    dp = info.get("data_path")
    need(isinstance(dp, str) and "{chunk_index:03d}" in dp and "{file_index:03d}" in dp, path,
         "data_path must hold {chunk_index:03d} and {file_index:03d} (the only placeholders Rerun substitutes)")
    need(info.get("video_path") is None, path, "video_path must be null: no video features here")
    feats = info.get("features")
    need(isinstance(feats, dict) and feats, path, "'features' must be a non-empty object")
    for name, ft in feats.items():
        where = f"{path} features.{name}"
        need("/" not in name, where, "no '/' in feature names (utils/feature_utils._validate_feature_names)")
        need(ft.get("dtype") in DTYPES, where, f"dtype {ft.get('dtype')!r} not one of {sorted(DTYPES)}")
        shape = ft.get("shape")
        need(isinstance(shape, list) and shape and all(is_int(s) and s > 0 for s in shape), where,
             "shape must be a list of positive integers")
        need("names" in ft, where, "'names' is required, null allowed (LeRobotDatasetMetadata.names)")
        if ft["dtype"] == "image":
            need(len(shape) == 3 and shape[2] in (1, 3), where, "image shape must be [height, width, 1 or 3]")
            need(ft["names"] == ["height", "width", "channels"], where, "image names must be "
                 "[\"height\", \"width\", \"channels\"] (utils/feature_utils.hw_to_dataset_features)")
        else:
            need(len(shape) == 1, where, "only 1-D shapes are handled (feature_utils.get_hf_features_from_features)")
    for name, dtype in DEFAULTS.items():
        need(feats.get(name, {}).get("dtype") == dtype and feats[name].get("shape") == [1], path,
             f"default feature '{name}' must be {{dtype: {dtype}, shape: [1]}} (DEFAULT_FEATURES)")
    return info


def expected_type(ft):  # feature_utils.get_hf_features_from_features, as datasets stores it
    if ft["dtype"] == "image":
        return IMAGE
    if ft["shape"] == [1]:  # datasets.Value: a plain column; a 1-long list fails datasets' cast
        return ARROW[ft["dtype"]]
    return pa.list_(ARROW[ft["dtype"]], ft["shape"][0])  # datasets.Sequence(length=n): fixed_size_list


def same_type(actual, want):  # a fixed_size_list's item field name ("item"/"element") does not matter
    if pa.types.is_fixed_size_list(want):
        return pa.types.is_fixed_size_list(actual) and (actual.list_size, actual.value_type) == (want.list_size, want.value_type)
    return actual == want


def check_png(cell, ft, where):  # datasets.Image decodes with PIL; Rerun EncodedImage sniffs the bytes
    b = cell["bytes"]
    need(b is not None, where, "image cell has null bytes")
    need(b[:8] == b"\x89PNG\r\n\x1a\n" and b[12:16] == b"IHDR", where, "image bytes are not a PNG")
    w, h, depth, colour = int.from_bytes(b[16:20], "big"), int.from_bytes(b[20:24], "big"), b[24], b[25]
    need([h, w] == ft["shape"][:2], where, f"PNG is {h}x{w} (h x w), shape says {ft['shape'][:2]}")
    c = ft["shape"][2]  # PIL gives 3 channels for colour type 2 (RGB), 1 for 0 (grey)
    need(colour == {3: 2, 1: 0}[c] and (depth == 8 or c == 1), where,
         f"PNG colour type {colour}, bit depth {depth} does not decode to {c} channels")


def check_data(root, info):
    feats = info["features"]
    files = sorted((root / "data").glob("*/*.parquet"))  # io_utils.load_nested_dataset
    need(files, root / "data", "no */*.parquet files")
    cols, rows_of = {k: [] for k in DEFAULTS}, {}  # rows_of: relative file path -> (first, end) row
    for f in files:
        schema = pq.read_schema(f)
        # datasets' cast_table_to_schema refuses extra columns ("column names don't match").
        need(set(schema.names) == set(feats), f, f"columns {sorted(schema.names)} != features {sorted(feats)}")
        for name, ft in feats.items():
            t = schema.field(name).type
            need(same_type(t, expected_type(ft)), f, f"column '{name}' is {t}, want {expected_type(ft)}")
        table, start = pq.read_table(f), len(cols["index"])
        for name in DEFAULTS:
            need(table[name].null_count == 0, f, f"column '{name}' has nulls")
            cols[name] += table[name].to_pylist()
        rows_of[f.relative_to(root).as_posix()] = (start, len(cols["index"]))
        for name in [n for n, ft in feats.items() if ft["dtype"] == "image"]:
            for row, cell in enumerate(table[name].to_pylist()):
                check_png(cell, feats[name], f"{f} row {row} '{name}'")
    n, where = len(cols["index"]), root / "data"
    need(n == info["total_frames"], where, f"{n} rows, info.json total_frames = {info['total_frames']}")
    # dataset_reader.get_item/_get_query_indices treat `index` as the absolute row number.
    need(cols["index"] == list(range(n)), where, "index must be 0..N-1 in file order")
    prev = -1
    for i, (e, fi, ts) in enumerate(zip(cols["episode_index"], cols["frame_index"], cols["timestamp"])):
        if e != prev:  # Rerun build_episode_row_index: each episode's rows are contiguous
            need(e == prev + 1, where, f"row {i}: episode_index {e} after {prev} (must be 0,1,2,... in order)")
            need(fi == 0, where, f"row {i}: episode {e} starts at frame_index {fi}, not 0")
        else:
            need(fi == cols["frame_index"][i - 1] + 1, where, f"row {i}: frame_index {fi} does not follow on")
        # dataset_writer.add_frame: timestamp = frame_index / fps
        need(abs(ts - fi / info["fps"]) <= 1e-4, where, f"row {i}: timestamp {ts} != frame_index/fps")
        prev = e
    need(prev + 1 == info["total_episodes"], where, f"{prev + 1} episodes, total_episodes = {info['total_episodes']}")
    return cols, rows_of


def check_tasks(root, info, cols):
    path = root / "meta/tasks.parquet"
    need(path.is_file(), path, "missing (io_utils.load_tasks)")
    t = pq.read_table(path)
    # Rerun LeRobotDatasetV3Tasks reads task_index (Int64) and __index_level_0__ (Utf8) only.
    need(t.schema.names == ["task_index", "__index_level_0__"], path, "columns must be task_index, __index_level_0__")
    need((t.schema.field(0).type, t.schema.field(1).type) == (pa.int64(), pa.string()), path,
         "task_index must be int64 and __index_level_0__ string (utf8)")
    # io_utils.load_tasks (pd.read_parquet) makes the strings the index only via the pandas metadata.
    meta = json.loads((t.schema.metadata or {}).get(b"pandas", b"{}"))
    need(meta.get("index_columns") == ["__index_level_0__"]
         and any(c.get("field_name") == "__index_level_0__" for c in meta.get("columns", [])), path,
         "schema metadata 'pandas' needs index_columns [\"__index_level_0__\"] and a 'columns' entry for it")
    idx, tasks = t["task_index"].to_pylist(), t["__index_level_0__"].to_pylist()
    # dataset_reader.get_item: task = tasks.iloc[task_index].name, so rows go in task_index order.
    need(idx == list(range(len(idx))), path, "task_index must be 0..T-1 in row order")
    need(None not in tasks and len(set(tasks)) == len(tasks), path, "task strings must be unique and non-null")
    need(len(tasks) == info["total_tasks"], path, f"{len(tasks)} tasks, total_tasks = {info['total_tasks']}")
    need(set(cols["task_index"]) <= set(idx), path, "the data uses a task_index not in tasks.parquet")
    return tasks


def check_episodes(root, info, cols, rows_of, tasks):
    d = root / "meta/episodes"
    for f in d.glob("*/*"):  # Rerun LeRobotEpisodeData reads every file in meta/episodes/*/ as Parquet
        need(f.suffix == ".parquet", f, "only .parquet files may be under meta/episodes/chunk-*/")
    files = sorted(d.glob("*/*.parquet"))  # io_utils.load_episodes
    need(files, d, "no */*.parquet files")
    t = pa.concat_tables([pq.read_table(f) for f in files])
    for c in EP_INTS:  # dataset_metadata._save_episode_metadata / dataset_writer._save_episode_data
        need(c in t.schema.names and t.schema.field(c).type == pa.int64(), d, f"column '{c}' missing or not int64")
    need("tasks" in t.schema.names and t.schema.field("tasks").type == pa.list_(pa.string()), d,
         "column 'tasks' (list<string>) missing")
    rows, at = t.to_pylist(), 0
    # dataset_metadata.get_data_file_path: self.episodes[ep_index] is by row position.
    need([r["episode_index"] for r in rows] == list(range(info["total_episodes"])), d,
         "episode_index must be 0..total_episodes-1 in row order")
    for r in rows:
        e, lo, hi = r["episode_index"], r["dataset_from_index"], r["dataset_to_index"]
        need(lo == at and hi - lo == r["length"] > 0, d,
             f"episode {e}: from {lo} to {hi}, length {r['length']} (must start at {at}, to - from == length > 0)")
        need(cols["episode_index"][lo:hi] == [e] * (hi - lo), d, f"episode {e}: data rows {lo}..{hi} are not all its own")
        file = info["data_path"].format(chunk_index=r["data/chunk_index"], file_index=r["data/file_index"])
        need(file in rows_of and rows_of[file][0] <= lo and hi <= rows_of[file][1], d,
             f"episode {e}: its rows are not in {file} (data/chunk_index, data/file_index)")
        used = {tasks[i] for i in cols["task_index"][lo:hi]}
        need(set(r["tasks"]) == used, d, f"episode {e}: tasks {r['tasks']} != its frames' tasks {sorted(used)}")
        at = hi
    need(at == info["total_frames"], d, f"episodes cover {at} frames, total_frames = {info['total_frames']}")


def check_stats(root, info):
    path = root / "meta/stats.json"
    need(path.is_file(), path, "missing: LeRobot writes it (dataset_metadata.save_episode); policies normalise with it")
    stats, warned = json.loads(path.read_text()), False
    for name, ft in info["features"].items():
        if ft["dtype"] == "string":  # compute_stats.compute_episode_stats skips strings, nothing else
            continue
        s = stats.get(name)
        need(isinstance(s, dict) and all(k in s for k in STATS), path, f"'{name}' needs {', '.join(STATS)}")
        need(isinstance(s["count"], list) and len(s["count"]) == 1 and is_int(s["count"][0]) and s["count"][0] > 0,
             path, f"'{name}'.count must be [positive int] (compute_stats._validate_stat_value)")
        image = ft["dtype"] == "image"  # per channel, shape [c, 1, 1], scaled to 0..1
        want = [ft["shape"][2], 1, 1] if image else ft["shape"]
        for k in [k for k in STATS[:4] + QUANTILES if k in s]:
            v = s[k]
            ok = isinstance(v, list) and len(v) == want[0]
            if image:
                ok = ok and all(isinstance(a, list) and len(a) == 1 and isinstance(a[0], list) and len(a[0]) == 1 for a in v)
            need(ok, path, f"'{name}'.{k} must have shape {want}")
            flat = [a[0][0] for a in v] if image else v
            need(all(is_int(x) or isinstance(x, float) and math.isfinite(x) for x in flat), path,
                 f"'{name}'.{k} holds a non-finite or non-numeric value (JSON null for NaN?)")
        if not warned and not all(q in s for q in QUANTILES):
            print(f"warning: {path}: '{name}' (and maybe others) lacks quantiles {QUANTILES}: "
                  "LeRobot >= 0.4 writes them; only QUANTILES normalisation needs them")
            warned = True


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: lerobot_check.py DIR")
    root = Path(sys.argv[1])
    try:  # re_lerobot lib.rs is_v3_lerobot_dataset
        need((root / "meta/episodes").is_dir() and (root / "data").is_dir(), root, "needs meta/episodes/ and data/")
        info = check_info(root)
        cols, rows_of = check_data(root, info)
        tasks = check_tasks(root, info, cols)
        check_episodes(root, info, cols, rows_of, tasks)
        check_stats(root, info)
    except Bad as e:
        sys.exit(f"lerobot_check: {e}")
    print(f"ok: {info['total_episodes']} episodes, {info['total_frames']} frames")


if __name__ == "__main__":
    main()
