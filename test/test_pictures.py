"""multileg animate and snapshots: the frames drawn hold the recorded body, checked against the
bag's own messages (lengths, joint angles, head pose), not against the model's geometry."""

import math

import numpy as np
import pytest
from PIL import Image

from multileg_ros import animation
from multileg_ros.core.gaits import make_gait
from multileg_ros.core.model import ChainParameters
from multileg_ros.core.offline import run as run_offline
from multileg_ros.ros.bags import read_run
from helpers import gait_recording, multileg, read_bag

LINK_LENGTH = 1.0  # sim_node's default (config/sim_node.yaml)


def world_points(frame, pixels):
    """The inverse of a frame's drawing transform, written out here: y is up in the world."""
    view = frame.view
    pixels = np.asarray(pixels, dtype=float)
    x = view.centre[0] + (pixels[..., 0] - view.width / 2.0) / view.scale
    y = view.centre[1] - (pixels[..., 1] - view.height / 2.0) / view.scale
    return np.stack((x, y), axis=-1)


def wrapped(angle):
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A lock-step bag of a direct wave, its body bent from the start (perturbation 0.2)."""
    from helpers import fresh_domain_id
    tmp_path = tmp_path_factory.mktemp('bag')
    bag, _ = gait_recording(tmp_path, fresh_domain_id(), 'direct', 12.0, 0.2)
    messages = read_bag(bag)
    joints = {msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec: msg
              for _, msg in messages['/joint_states']}
    poses = {msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec: msg
             for _, msg in messages['/head_pose']}
    return bag, joints, poses


@pytest.mark.nodes
def test_each_drawn_frame_is_the_recorded_body(recorded, tmp_path):
    bag, joints, poses = recorded
    out = tmp_path / 'walk.gif'
    result = multileg('animate', bag, '--out', out, '--fps', 5, '--start', 2, '--end', 12)
    assert result.returncode == 0, result.stderr
    assert '100% (51 / 51 frames)' in result.stderr
    written = Image.open(out)
    assert written.n_frames == 51

    frames = animation.BodyAnimation(read_run(bag), fps=5, start=2, end=12)
    for index in (0, 17, 50):
        frame = frames.frame(index)
        stamp = round(frame.time * 1e9)
        assert stamp in joints and stamp in poses, frame.time
        assert frame.time == pytest.approx(2 + index / 5, abs=1e-9)
        world = world_points(frame, frame.segments)  # (N, 2, front/rear, x/y)
        front, rear = world[:, 0], world[:, 1]
        axis = front - rear
        assert np.hypot(axis[:, 0], axis[:, 1]) == pytest.approx(LINK_LENGTH, abs=1e-9)
        np.testing.assert_allclose(front[1:], rear[:-1], atol=1e-9)  # a chain
        yaws = np.arctan2(axis[:, 1], axis[:, 0])
        recorded_angles = np.asarray(joints[stamp].position)
        assert np.abs(recorded_angles).max() > 0.05  # a bent body, not a straight line
        np.testing.assert_allclose(wrapped(yaws[:-1] - yaws[1:] - recorded_angles), 0.0,
                                   atol=1e-9)
        pose = poses[stamp].pose
        assert front[0] == pytest.approx((pose.position.x, pose.position.y), abs=1e-9)
        head_yaw = 2.0 * math.atan2(pose.orientation.z, pose.orientation.w)
        assert wrapped(yaws[0] - head_yaw) == pytest.approx(0.0, abs=1e-9)
        # The picture holds the links where the segments say, and the GIF holds the picture.
        for front_px, rear_px in frame.segments:
            middle = tuple(int(round(c)) for c in (front_px + rear_px) / 2.0)
            assert frame.image.getpixel(middle) != animation.BACKGROUND
        written.seek(index)
        assert np.array_equal(np.asarray(written.convert('RGB')),
                              np.asarray(frame.image.convert('RGB')))


@pytest.mark.quick
def test_the_fixed_frame_holds_the_whole_window():
    run = run_offline(ChainParameters(), make_gait('direct'), 30.0, method='rk4',
                      output_interval=0.1)
    frames = animation.BodyAnimation(run, fps=2, follow=False, size=(320, 240))
    views = {frames.frame(index).view for index in range(len(frames))}
    assert len(views) == 1
    for index in (0, len(frames) - 1):
        segments = frames.frame(index).segments
        assert segments.min() >= 0 and segments[..., 0].max() <= 320
        assert segments[..., 1].max() <= 240


@pytest.mark.nodes
def test_a_time_outside_the_run_is_refused_in_one_line(recorded, tmp_path):
    bag, _, _ = recorded
    result = multileg('snapshots', bag, '--times', '1,50', '--out', tmp_path / 'shape.png')
    assert result.returncode == 2
    assert result.stderr.strip() == 'multileg: error: time 50 is outside the run (0 ... 12)'
    result = multileg('animate', bag, '--out', tmp_path / 'walk.webm')
    assert result.returncode == 2 and 'must end in .gif or .mp4' in result.stderr
    # An offline run is not integrated for a time it would not reach.
    result = multileg('snapshots', '--gait', 'direct', '--t-end', '10', '--times', '5,20',
                      '--out', tmp_path / 'shape.png')
    assert result.returncode == 2
    assert result.stderr.strip() == 'multileg: error: time 20 is outside the run (0 ... 10)'
    assert 'done in' not in result.stderr


@pytest.mark.nodes
def test_snapshots_draw_the_chosen_times(recorded, tmp_path):
    bag, _, _ = recorded
    for layout in ('side', 'overlay'):
        out = tmp_path / f'{layout}.png'
        result = multileg('snapshots', bag, '--times', '0,6,12', '--layout', layout,
                          '--out', out)
        assert result.returncode == 0, result.stderr
        with Image.open(out) as image:
            assert image.format == 'PNG' and image.width > 400


@pytest.mark.quick
def test_an_mp4_is_written_where_ffmpeg_is_found(tmp_path):
    assert animation.find_ffmpeg() is not None  # the test extra brings imageio-ffmpeg
    out = tmp_path / 'walk.mp4'
    result = multileg('animate', '--gait', 'retrograde', '--t-end', '3', '--method', 'rk4',
                      '--out', out)
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[4:8] == b'ftyp'


@pytest.mark.quick
def test_without_ffmpeg_the_command_says_what_to_install(monkeypatch, tmp_path, capsys):
    from multileg_ros.cli.main import main
    monkeypatch.setattr(animation, 'find_ffmpeg', lambda: None)
    status = main(['animate', '--gait', 'direct', '--out', str(tmp_path / 'walk.mp4')])
    error = capsys.readouterr().err.strip()
    assert status == 2 and error == f'multileg: error: {animation.FFMPEG_HINT}'
    assert not (tmp_path / 'walk.mp4').exists()


@pytest.mark.quick
def test_the_demo_snapshots_show_the_onset_or_an_early_time():
    from multileg_ros.cli.pictures import snapshot_times
    run = run_offline(ChainParameters(), make_gait('constant'), 50.0, method='rk4',
                      output_interval=0.5)
    assert snapshot_times(run, 31.5) == [31.5, 50.0]
    assert snapshot_times(run, None) == [5.0, 50.0]
