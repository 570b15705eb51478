"""The frozen object detector: a pluggable interface, the built-in CenterNet and the paper's reward.

Typical use: ``detector = load_builtin_detector()``, ``detections = detector.detect(rgb)`` and
``reward_table(detections, gt_boxes, gt_classes, len(detector.class_names))``.
"""

from activeview.detection.checkpoint import (
    DetectorWeightsError,
    detector_from_config,
    load_builtin_detector,
    load_detector,
)
from activeview.detection.interface import Detections, Detector, pack_detections
from activeview.detection.reward import RewardTable, box_iou, reward_table

__all__ = [
    "Detections",
    "Detector",
    "DetectorWeightsError",
    "RewardTable",
    "box_iou",
    "detector_from_config",
    "load_builtin_detector",
    "load_detector",
    "pack_detections",
    "reward_table",
]
