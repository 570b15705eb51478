"""Small helpers every layer may use: strict config loading, checksums, the user-facing errors."""

from activeview.utils.config import from_mapping, load_yaml, stable_hash
from activeview.utils.errors import ConfigError, UserError
from activeview.utils.hashing import file_sha256

__all__ = ["ConfigError", "UserError", "file_sha256", "from_mapping", "load_yaml", "stable_hash"]
