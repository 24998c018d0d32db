"""The Basilisk plant through the launcher (issue 16): a bad orbit in the parameter file is
one line and exit status 2 (the full LEO flight on Basilisk is a bench item, not a test)."""
from pathlib import Path

import pytest
import yaml

from debris_bringup.config_files import config_file
from debris_bringup.launcher import main as mission_main


@pytest.mark.parametrize('orbit, needle', [
    ({'eccentricity': 1.0}, 'orbit.eccentricity: must be in [0, 1) (a closed orbit)'),
    ({'altitude_m': 200.0e3, 'eccentricity': 0.2},
     'below the Earth\'s surface (R_E = 6378.137 km)'),
])
def test_a_bad_orbit_is_one_line_and_exit_2(orbit, needle, tmp_path: Path, capsys):
    params = yaml.safe_load(config_file('leo_basilisk.yaml').read_text())
    params['chaser_sim']['ros__parameters']['orbit'].update(orbit)
    path = tmp_path / 'bad_orbit.yaml'
    path.write_text(yaml.safe_dump(params))
    code = mission_main(['--world', str(config_file('leo_world.yaml')), '--params', str(path),
                         '--run-dir', str(tmp_path / 'run'), '--timeout', '120'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith('mission: error: ') and needle in err[0], err
