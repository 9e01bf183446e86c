"""Plugin libraries (``cl1 --plugin PATH``): ``load(path)`` loads a library and trusts it,
so its systems and kernels are usable by name and world files naming the same file may open
it; ``loaded()`` lists every library loaded in this process. A world file's other libraries
are opened only when pinned with a matching ``sha256``, or with
``World.load(path, trust_plugins=True)``.
"""

from ._cl1 import load, loaded

__all__ = ["load", "loaded"]
