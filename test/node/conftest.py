"""Node level: every test runs with an initialised rclpy context of its own."""
import pytest

from debris_testing.fixtures import rclpy_context


@pytest.fixture(autouse=True)
def ros_context():
    """rclpy initialised for the test, shut down after it (nodes left over die with it)."""
    yield from rclpy_context()
