import pytest

from activeview.data.build import build_dataset
from activeview.world.config import load_world_config


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """The tiny world built with the shipped detector: real rewards, seconds to build."""
    out = tmp_path_factory.mktemp("tiny") / "dataset"
    build_dataset(load_world_config("configs/world/tiny.yaml"), out, workers=2, progress=False)
    return out
