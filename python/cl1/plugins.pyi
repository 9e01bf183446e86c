from os import PathLike
from typing import Any, Dict, List, Union

def load(path: Union[str, PathLike]) -> Dict[str, Any]:
    """Loads and trusts the plugin library at `path` (as `cl1 --plugin PATH`)."""

def loaded() -> List[Dict[str, Any]]:
    """Every plugin library loaded in this process."""
