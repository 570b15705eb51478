"""activeview: active object detection with Decision Transformers.

Importing the package registers its gymnasium environments. The entry points are strings, so
nothing beyond gymnasium is imported until an environment is made.
"""

import gymnasium

__version__ = "0.1.0"

ENV_ID = "activeview/ActiveObjectDetection-v0"

gymnasium.register(
    id=ENV_ID,
    entry_point="activeview.envs.active_detection:ActiveObjectDetectionEnv",
    vector_entry_point="activeview.envs.vector:ActiveObjectDetectionVectorEnv",
)

__all__ = ["ENV_ID", "__version__"]
