"""Style: the whole tree passes ament_flake8 (ROS 2's flake8 configuration, 99 columns)."""
from ament_flake8.main import main_with_errors


def test_flake8_clean(repo):
    rc, errors = main_with_errors(argv=[str(repo / d) for d in ('src', 'test', 'bench')])
    assert rc == 0, f'{len(errors)} flake8 errors:\n' + '\n'.join(errors)
