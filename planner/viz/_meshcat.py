"""The meshcat imports, in one place: meshcat 0.3.2 imports pyzmq's deprecated `zmq.eventloop`.

Every module of `planner.viz` takes meshcat from here, so the deprecation warning is
silenced whichever of them is imported first; `umsgpack` is meshcat's command encoding.
"""

from __future__ import annotations

import warnings

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    import umsgpack
    from meshcat.animation import Animation
    from meshcat.servers import zmqserver
    from meshcat.visualizer import ViewerWindow

__all__ = ["Animation", "ViewerWindow", "meshcat", "mg", "umsgpack", "zmqserver"]
