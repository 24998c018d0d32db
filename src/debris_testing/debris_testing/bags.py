"""Reading a recorded bag back in the tests, independently of debris_analysis (no rclpy)."""
from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def transforms(bag_dir: Path, topic: str) -> list:
    """Every geometry_msgs/TransformStamped recorded on ``topic`` (a TF topic), in order."""
    with open(next(Path(bag_dir).glob('*.mcap')), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [t for _, _, _, msg in reader.iter_decoded_messages(topics=[topic])
                for t in msg.transforms]
