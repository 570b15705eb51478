"""activeview: active object detection with Decision Transformers."""

__version__ = "0.1.0"
