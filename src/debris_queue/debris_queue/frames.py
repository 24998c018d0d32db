"""The static frames of a world (no ROS): the dock and every target, children of the world frame.

The queue node broadcasts them on /tf_static (``map -> dock``, ``map -> <target name>``); the
simulator broadcasts the moving ``map -> chaser``.
"""
from __future__ import annotations

import numpy as np

from debris_core.checks import is_frame_id
from debris_core.world import World


def static_frames(world: World, dock_frame_id: str = 'dock',
                  target_frame_prefix: str = '') -> list[tuple[str, np.ndarray]]:
    """Return ``[(child frame, position in world.frame_id (m))]``: the dock, then the targets.

    A target's frame is ``target_frame_prefix`` + its name (world-file order). ``ValueError``
    if a name is not a tf2 frame name (empty, leading '/', spaces) or two frames, or a frame
    and the world frame, coincide.
    """
    frames = [(dock_frame_id, world.dock)] + [
        (target_frame_prefix + name, point)
        for name, point in zip(world.target_names, world.targets)]
    seen = {world.frame_id}
    for child, _ in frames:
        if not is_frame_id(child):
            raise ValueError(f'frame {child!r} is not a frame name (non-empty, no leading /, '
                             'no spaces)')
        if child in seen:
            raise ValueError(f'frame {child!r} is used twice (world frame '
                             f'{world.frame_id!r}, dock frame {dock_frame_id!r}, targets)')
        seen.add(child)
    return frames
