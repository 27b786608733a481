"""What a stock Humble ``ros2 bag`` reads of a bag, field by field, written from its source
(branch humble of ros2/rosbag2), independent of the writer:

- ``rosbag2_storage/src/rosbag2_storage/metadata_io.cpp``: ``convert<BagMetadata>::decode``
  and the converters it calls (yaml-cpp ``as<T>()``: a string is any scalar, never a
  sequence or a map; integers are unsigned where the C++ type is);
- ``rosbag2_cpp/src/rosbag2_cpp/readers/sequential_reader.cpp``: the storage is the
  metadata's ``storage_identifier``, the files its ``relative_file_paths``;
- ``rosbag2/package.xml``: a stock install brings ``rosbag2_storage_default_plugins``, whose
  only storage is ``sqlite3``;
- ``rosbag2_storage_default_plugins/src/.../sqlite/sqlite_storage.cpp``: the reader's queries
  (``read_db_schema_version``, ``fill_topics_and_types``, ``prepare_for_reading``);
- ``rosbag2_transport/src/rosbag2_transport/qos.cpp``: ``convert<Rosbag2QoS>::decode`` of each
  entry of the ``offered_qos_profiles`` string, as ``ros2 bag play`` reads it.
"""

from pathlib import Path
import sqlite3

import yaml

STOCK_STORAGE = ('sqlite3',)


class HumbleCannotRead(Exception):
    """What Humble's reader would throw, and why."""


def _node(mapping, key, where):
    if not isinstance(mapping, dict) or key not in mapping:
        raise HumbleCannotRead(f'{where}: no {key!r} (YAML::TypedBadConversion)')
    return mapping[key]


def _string(mapping, key, where):
    value = _node(mapping, key, where)
    if isinstance(value, (list, dict)) or value is None:
        raise HumbleCannotRead(f'{where}.{key}: as<std::string>() of a non-scalar {value!r}')
    return str(value)


def _unsigned(mapping, key, where):
    value = _node(mapping, key, where)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise HumbleCannotRead(f'{where}.{key}: as<uint64_t>() of {value!r}')
    return value


def _integer(mapping, key, where):
    value = _node(mapping, key, where)
    if isinstance(value, bool) or not isinstance(value, int):
        raise HumbleCannotRead(f'{where}.{key}: as<int>() of {value!r}')
    return value


def _boolean(mapping, key, where):
    value = _node(mapping, key, where)
    if not isinstance(value, bool):
        raise HumbleCannotRead(f'{where}.{key}: as<bool>() of {value!r}')
    return value


def _nanoseconds(mapping, key, where):
    return _unsigned(_node(mapping, key, where), 'nanoseconds', f'{where}.{key}')


def _time_point(mapping, key, where):
    return _unsigned(_node(mapping, key, where), 'nanoseconds_since_epoch', f'{where}.{key}')


def read_metadata(bag):
    """``metadata.yaml`` as Humble's ``MetadataIo::read_metadata`` decodes it."""
    document = yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())
    node = _node(document, 'rosbag2_bagfile_information', 'metadata.yaml')
    where = 'rosbag2_bagfile_information'
    metadata = {
        'version': _integer(node, 'version', where),
        'storage_identifier': _string(node, 'storage_identifier', where),
        'duration': _nanoseconds(node, 'duration', where),
        'starting_time': _time_point(node, 'starting_time', where),
        'message_count': _unsigned(node, 'message_count', where),
    }
    version = metadata['version']
    topics = _node(node, 'topics_with_message_count', where)
    if not isinstance(topics, list):
        raise HumbleCannotRead(f'{where}.topics_with_message_count is no sequence')
    metadata['topics'] = []
    for index, entry in enumerate(topics):
        at = f'{where}.topics_with_message_count[{index}]'
        topic = _node(entry, 'topic_metadata', at)
        qos = (_string(topic, 'offered_qos_profiles', f'{at}.topic_metadata')
               if version >= 4 else '')
        metadata['topics'].append({
            'name': _string(topic, 'name', f'{at}.topic_metadata'),
            'type': _string(topic, 'type', f'{at}.topic_metadata'),
            'serialization_format': _string(topic, 'serialization_format',
                                            f'{at}.topic_metadata'),
            'offered_qos_profiles': qos,
            'message_count': _unsigned(entry, 'message_count', at),
        })
    paths = _node(node, 'relative_file_paths', where)
    if not isinstance(paths, list) or not all(isinstance(p, str) for p in paths):
        raise HumbleCannotRead(f'{where}.relative_file_paths is no sequence of strings')
    metadata['relative_file_paths'] = paths
    if version >= 3:
        metadata['compression_format'] = _string(node, 'compression_format', where)
        metadata['compression_mode'] = _string(node, 'compression_mode', where)
    if version >= 5:
        files = _node(node, 'files', where)
        if not isinstance(files, list):
            raise HumbleCannotRead(f'{where}.files is no sequence')
        for index, entry in enumerate(files):
            at = f'{where}.files[{index}]'
            _string(entry, 'path', at)
            _time_point(entry, 'starting_time', at)
            _nanoseconds(entry, 'duration', at)
            _unsigned(entry, 'message_count', at)
    return metadata


def decode_qos_profiles(text):
    """The ``offered_qos_profiles`` string as ``ros2 bag play`` on Humble decodes it."""
    if not text:
        return []
    profiles = yaml.safe_load(text)
    if not isinstance(profiles, list):
        raise HumbleCannotRead(f'offered_qos_profiles is no sequence: {text!r}')
    decoded = []
    for index, profile in enumerate(profiles):
        at = f'offered_qos_profiles[{index}]'
        entry = {name: _integer(profile, name, at)
                 for name in ('history', 'reliability', 'durability', 'liveliness', 'depth')}
        for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
            duration = _node(profile, name, at)
            entry[name] = (_unsigned(duration, 'sec', f'{at}.{name}'),
                           _unsigned(duration, 'nsec', f'{at}.{name}'))
        entry['avoid_ros_namespace_conventions'] = _boolean(
            profile, 'avoid_ros_namespace_conventions', at)
        decoded.append(entry)
    return decoded


def read_messages(bag, metadata):
    """Every message as Humble's sqlite3 storage reads it: ``[(topic, timestamp, data)]``."""
    if metadata['storage_identifier'] not in STOCK_STORAGE:
        raise HumbleCannotRead(f"storage {metadata['storage_identifier']!r}: a stock Humble "
                               'install has only sqlite3')
    messages = []
    for relative in metadata['relative_file_paths']:
        database = sqlite3.connect(f'file:{Path(bag) / relative}?mode=ro', uri=True)
        try:
            tables = {row[0] for row in database.execute(
                "SELECT name FROM sqlite_master WHERE type='table'")}
            if 'schema' in tables:
                version = database.execute('SELECT schema_version from schema;').fetchone()[0]
                if version >= 3:
                    database.execute('SELECT ros_distro from schema;').fetchone()
            columns = {row[1] for row in database.execute('PRAGMA table_info(topics)')}
            if 'offered_qos_profiles' in columns:
                topics = database.execute('SELECT name, type, serialization_format, '
                                          'offered_qos_profiles FROM topics ORDER BY id;')
                for _, _, _, qos in topics.fetchall():
                    if not isinstance(qos, str):
                        raise HumbleCannotRead(f'topics.offered_qos_profiles is {qos!r}')
                    decode_qos_profiles(qos)
            messages += database.execute(
                'SELECT topics.name, timestamp, data FROM messages JOIN topics ON '
                'messages.topic_id = topics.id ORDER BY messages.timestamp, '
                'messages.id;').fetchall()
        finally:
            database.close()
    return messages
