"""Checks a `dataset --format coco` folder with pycocotools against the recordings' own truth.

Usage: coco_check.py OUT/annotations/instances.json

Loads the file with pycocotools.coco.COCO; for every annotation decodes its segmentation with
annToMask and compares it, pixel for pixel, with the brick's pixels in the recording's
/gt/instances image of the same stamp (decoded here with the `mcap` and `mcap_ros2` packages,
not by duplo-batch); checks area and bbox against the decoded mask, every painted brick of each
written frame against the annotations (none missing, none extra), and every PNG against the
recording's colour frame; then runs COCOeval (segm and bbox) with the ground truth as the
detections (score 1). Prints one JSON object of counts and APs on stdout.
"""
import contextlib
import json
import os
import sys

import imageio.v3 as iio
import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from pycocotools import mask as mask_utils
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

COLOR = "/camera/color/image_raw"
INSTANCES = "/gt/instances"


def pixels(msg):
    """A sensor_msgs/Image as a numpy array (rgb8 or mono16)."""
    h, w, step = msg.height, msg.width, msg.step
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(h, step)
    if msg.encoding == "rgb8":
        return raw[:, : 3 * w].reshape(h, w, 3)
    if msg.encoding == "mono16":
        dtype = ">u2" if msg.is_bigendian else "<u2"
        return raw[:, : 2 * w].copy().view(dtype).reshape(h, w).astype(np.uint16)
    raise ValueError(f"unexpected encoding {msg.encoding}")


def frames_of(path, stamps):
    """{stamp_ns: {topic: array}} of the colour and instance images at `stamps` (header stamps)."""
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=[COLOR, INSTANCES]):
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if stamp in stamps:
                out.setdefault(stamp, {})[channel.topic] = pixels(msg)
    return out


def quiet(fn, *args):
    """Runs fn with pycocotools' progress prints sent to stderr (stdout is our JSON)."""
    with contextlib.redirect_stdout(sys.stderr):
        return fn(*args)


def evaluate(coco, dets, iou_type):
    if not dets:
        return -1.0
    res = quiet(coco.loadRes, dets)
    ev = COCOeval(coco, res, iou_type)
    quiet(ev.evaluate)
    quiet(ev.accumulate)
    quiet(ev.summarize)
    return float(ev.stats[0])


def main():
    ann_file = sys.argv[1]
    images_dir = os.path.join(os.path.dirname(os.path.dirname(ann_file)), "images")
    coco = quiet(COCO, ann_file)
    anns = coco.loadAnns(coco.getAnnIds())
    images = coco.loadImgs(coco.getImgIds())

    by_recording = {}
    for img in images:
        by_recording.setdefault(img["recording"], set()).add(img["stamp_ns"])
    truth = {}
    for path, stamps in by_recording.items():
        for stamp, topics in frames_of(path, stamps).items():
            truth[(path, stamp)] = topics

    r = dict(
        images=len(images),
        annotations=len(anns),
        categories=len(coco.getCatIds()),
        unique_image_ids=len({i["id"] for i in images}),
        unique_annotation_ids=len({a["id"] for a in anns}),
        compressed_rle=sum(isinstance(a["segmentation"]["counts"], str) for a in anns),
        frames_without_truth=0,
        png_mismatch=0,
        masks_checked=0,
        mask_mismatch_pixels=0,
        area_mismatch=0,
        bbox_mismatch=0,
        missing=0,
        extra=0,
        visible_pixels=0,
    )
    anns_of = {}
    for a in anns:
        anns_of.setdefault(a["image_id"], []).append(a)
    for img in images:
        topics = truth.get((img["recording"], img["stamp_ns"]), {})
        if COLOR not in topics or INSTANCES not in topics:
            r["frames_without_truth"] += 1
            continue
        png = iio.imread(os.path.join(images_dir, img["file_name"]))
        if png.shape != topics[COLOR].shape or not np.array_equal(png, topics[COLOR]):
            r["png_mismatch"] += 1
        ids = topics[INSTANCES]
        painted = {int(v) for v in np.unique(ids) if v != 0}
        mine = anns_of.get(img["id"], [])
        labelled = {a["instance_id"] for a in mine}
        r["missing"] += len(painted - labelled)
        r["extra"] += len(labelled - painted)
        for a in mine:
            m = coco.annToMask(a)
            want = (ids == a["instance_id"]).astype(np.uint8)
            r["masks_checked"] += 1
            r["mask_mismatch_pixels"] += int(np.count_nonzero(m != want))
            r["visible_pixels"] += int(m.sum())
            if int(m.sum()) != a["area"]:
                r["area_mismatch"] += 1
            rle = mask_utils.encode(np.asfortranarray(m))
            if list(mask_utils.toBbox(rle)) != list(a["bbox"]):
                r["bbox_mismatch"] += 1

    segm = [
        dict(image_id=a["image_id"], category_id=a["category_id"], segmentation=a["segmentation"], score=1.0)
        for a in anns
    ]
    boxes = [dict(image_id=a["image_id"], category_id=a["category_id"], bbox=a["bbox"], score=1.0) for a in anns]
    r["ap_segm"] = evaluate(coco, segm, "segm")
    r["ap_bbox"] = evaluate(coco, boxes, "bbox")
    print(json.dumps(r))


if __name__ == "__main__":
    main()
