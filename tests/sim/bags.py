"""Tests write their own small ROS bags (ROS 1 and ROS 2) with rosbags' writers, from sensor frames
(``sim.bag_writer.write_bag``, re-exported here), and frames of the simulator with a wide laser."""

from __future__ import annotations

import math

from sim.bag_writer import T0, write_bag
from sim.lidar import LidarConfig
from sim.sensors import SensorFrame
from sim.world import World

__all__ = ["T0", "WIDE", "world_frames", "write_bag"]

WIDE = LidarConfig(
    n_beams=768,
    angle_min=-math.radians(135),
    angle_increment=math.radians(270) / 767,
    range_min=0.05,
    range_max=11.0,
)
"""A 768-beam laser over 270 degrees, 11 m (a Hokuyo UTM-30LX-like layout)."""


def world_frames(
    seconds: float, lidar: LidarConfig = WIDE, scenario: str = "recycle-bin", seed: int = 0
) -> list[SensorFrame]:
    """Frames of babbling in the simulator with the given laser."""
    from grounding.actions.babbling import Babbler

    world = World(scenario, lidar=lidar, seed=seed)
    frame = world.frame
    babbler = Babbler(seed)
    frames = [frame]
    for _ in range(round(seconds / 0.1)):
        frame = world.step(babbler.at(frame.t))
        frames.append(frame)
    return frames
