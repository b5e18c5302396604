"""Recorded data in: `agrnav replay` runs a ROS 1 / ROS 2 bag or MCAP file through the simulator's mapping,
network and planner, frame by frame, without a ROS install (docs/CONTRACTS.md, "Replay").

- `agrnav.replay.recording`: the recording (rosbags), its topics and messages as numbers;
- `agrnav.replay.frames`: the frames (optical -> body -> world), the camera mount, the pose of a frame,
  a depth image as the simulator's rays;
- `agrnav.replay.settings`: what to replay and how (`ReplaySettings`) and its checks;
- `agrnav.replay.inputs`: what is read from the recording before the loop (intrinsics, poses, the map's extent);
- `agrnav.replay.run`: the replay loop and its output folder (`replay`);
- `agrnav.replay.foxglove`: `replay.mcap`, the replay as a file Foxglove opens.

The optional packages (rosbags, mcap) are imported on first use: `pip install -c constraints.txt -e ".[replay]"`.
"""

from agrnav.replay.run import OUTPUT_FILES, ReplaySettings, replay

__all__ = ["OUTPUT_FILES", "ReplaySettings", "replay"]
