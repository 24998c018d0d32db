"""The recorder's transport choice (debris_bag.transport): the project's profile only where
the user made no choice of their own, and the profile is a Fast DDS XML file that says what it
changes."""
import xml.etree.ElementTree as ET

import pytest

from debris_bag import transport
from debris_bag.transport import choose_transport, PROFILE_ENV, PROFILE_FILE

NS = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_no_choice_of_the_user_names_the_project_profile(tmp_path):
    env = {}
    line = choose_transport(env, tmp_path)
    assert env == {PROFILE_ENV: str(PROFILE_FILE)}
    assert line.startswith('transport: recorder_transport.xml')


@pytest.mark.parametrize('env, needle', [
    ({PROFILE_ENV: '/etc/my_profile.xml'}, 'the profile /etc/my_profile.xml'),
    ({'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}, 'UDPv4 (FASTDDS_BUILTIN_TRANSPORTS)'),
    ({'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}, 'the defaults of rmw_cyclonedds_cpp'),
], ids=['own_profile', 'builtin_transports', 'other_middleware'])
def test_a_choice_of_the_user_is_kept_and_named(tmp_path, env, needle):
    before = dict(env)
    line = choose_transport(env, tmp_path)
    assert env == before and needle in line


def test_fast_dds_middleware_named_explicitly_still_gets_the_profile(tmp_path):
    env = {'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}
    choose_transport(env, tmp_path)
    assert env[PROFILE_ENV] == str(PROFILE_FILE)


def test_a_profile_in_the_working_directory_is_kept(tmp_path):
    (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<dds/>')
    env = {}
    assert 'working directory' in choose_transport(env, tmp_path) and env == {}


def test_a_missing_profile_file_is_an_error_not_a_silent_default(tmp_path, monkeypatch):
    monkeypatch.setattr(transport, 'PROFILE_FILE', tmp_path / 'gone.xml')
    with pytest.raises(transport.TransportProfileMissing, match='gone.xml is missing'):
        choose_transport({}, tmp_path)


def test_profile_keeps_both_builtin_transports_and_sets_the_stall_limits():
    root = ET.parse(PROFILE_FILE).getroot()
    descriptors = {d.findtext('dds:transport_id', namespaces=NS): d
                   for d in root.iterfind('.//dds:transport_descriptor', NS)}
    assert {d.findtext('dds:type', namespaces=NS) for d in descriptors.values()} == \
        {'SHM', 'UDPv4'}
    shm = next(d for d in descriptors.values() if d.findtext('dds:type', namespaces=NS) == 'SHM')
    assert int(shm.findtext('dds:port_queue_capacity', namespaces=NS)) > 512  # Fast DDS's
    assert int(shm.findtext('dds:healthy_check_timeout_ms', namespaces=NS)) > 1000  # defaults
    participant = root.find('.//dds:participant', NS)
    assert participant.get('is_default_profile') == 'true'
    used = [t.text for t in participant.iterfind('.//dds:userTransports/dds:transport_id', NS)]
    assert sorted(used) == sorted(descriptors)
    assert participant.findtext('.//dds:useBuiltinTransports', namespaces=NS) == 'false'
