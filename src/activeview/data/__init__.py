"""Interactive datasets: building, storing and loading every pre-rendered pose of a world."""

from activeview.data.bank import Episodes, SceneBank
from activeview.data.loader import load_bank
from activeview.data.storage import DatasetError

__all__ = ["DatasetError", "Episodes", "SceneBank", "load_bank"]
