"""convmotion.ros, the ROS 2 node, in one process over a local DDS (scripts/test-ros.sh sets
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a domain of its own): the CMU walking test file
as a 17-joint (h36m17), z-up, metre, 30 Hz tracker stream (test_trackers.h36m17_stream)
published as PoseArray, each trajectory the node publishes against the library's own
TrackerForecaster fed the same frames; two people at once, a person leaving, the diagnostics
of an implausible and of a diverged stream, and every kind of bad message.

Skipped where the ROS 2 wheels are not installed (pip install ".[ros]").
"""
from __future__ import annotations

import collections
import os
import time
import warnings

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Pose, PoseArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

import convmotion  # noqa: E402
from convmotion.ros import FORECAST, INPUT, MARKERS, ForecastNode, skeleton_edges  # noqa: E402

from test_convmotion import MODEL, REPO  # noqa: E402
from test_trackers import LWRIST, h36m17_stream  # noqa: E402

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # never off this machine
HORIZON = 25
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope="module")
def model():
    return convmotion.Model.load(MODEL)


@pytest.fixture(scope="module")
def stream(model):
    return h36m17_stream(model)


class Harness:
    """The node (rate_hz 0: the test ticks it) and a peer node publishing each body's poses
    and recording what comes back, spun by one executor in this thread."""

    def __init__(self, **params) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        defaults = {"model": MODEL, "rate_hz": 0.0, "input_reliability": "reliable", "horizon": HORIZON,
                    "diagnostics_period_s": 3600.0}
        overrides = [Parameter(k, value=v) for k, v in {**defaults, **params}.items()]
        self.node = ForecastNode(context=self.context, parameter_overrides=overrides)
        self.peer = rclpy.create_node("peer", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.peer)
        self.pubs = {}
        self.trajectories = collections.defaultdict(list)
        self.markers = collections.defaultdict(list)
        self.statuses = []  # every DiagnosticStatus on /diagnostics, in order
        self.peer.create_subscription(DiagnosticArray, "/diagnostics", lambda a: self.statuses.extend(a.status),
                                      RELIABLE)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.peer.destroy_node()
        rclpy.shutdown(context=self.context)

    def add_body(self, body_id: str) -> None:
        base = f"/humans/bodies/{body_id}/"
        self.pubs[body_id] = self.peer.create_publisher(PoseArray, base + INPUT, RELIABLE)
        self.peer.create_subscription(MultiDOFJointTrajectory, base + FORECAST,
                                      lambda m: self.trajectories[body_id].append(m), RELIABLE)
        self.peer.create_subscription(MarkerArray, base + MARKERS, lambda m: self.markers[body_id].append(m),
                                      RELIABLE)
        self.spin_until(lambda: body_id in self.node.bodies and self.pubs[body_id].get_subscription_count() > 0)

    def spin_until(self, done, timeout_s: float = 10.0) -> None:
        end = time.monotonic() + timeout_s
        while not done():
            assert time.monotonic() < end, "timed out"
            self.executor.spin_once(timeout_sec=0.01)

    def send(self, body_id: str, xyz, stamp_ns: int, frame_id: str = "map") -> None:
        """Publishes one frame and spins until the node has taken it (pushed or dropped)."""
        msg = PoseArray()
        msg.header.frame_id = frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        for x, y, z in np.asarray(xyz, dtype=np.float64):
            p = Pose()
            p.position.x, p.position.y, p.position.z = float(x), float(y), float(z)
            msg.poses.append(p)
        body = self.node.bodies[body_id]
        before = (body.health.frames_in, body.health.bad, id(body.health))
        self.pubs[body_id].publish(msg)
        self.spin_until(lambda: (body.health.frames_in, body.health.bad, id(body.health)) != before)

    def tick(self, expect: "dict[str, int]") -> None:
        """Ticks the node and spins until each body has `expect` trajectories."""
        self.node.tick()
        self.spin_until(lambda: all(len(self.trajectories[b]) == n for b, n in expect.items()))

    def status(self, body_id: str) -> DiagnosticStatus:
        mine = [s for s in self.statuses if s.hardware_id == body_id]
        assert mine, f"no status for {body_id}"
        return mine[-1]


@pytest.fixture
def harness():
    made = []

    def make(**params):
        made.append(Harness(**params))
        return made[-1]

    yield make
    for h in made:
        h.close()


def values(status: DiagnosticStatus) -> "dict[str, str]":
    return {kv.key: kv.value for kv in status.values}


def stamp_ns(t_s: float) -> int:
    return int(round(t_s * 1e9))


def replay(h: Harness, streams: "dict[str, tuple]", model) -> "dict[str, list]":
    """Publishes each body's (times, xyz) frame by frame, interleaved, ticking after every
    frame; each body's reference TrackerForecaster takes the same frames at the same times.
    -> each body's reference forecasts, one per tick that had new grid frames once ready."""
    refs = {b: convmotion.TrackerForecaster(model, "h36m17", units="m", up="z") for b in streams}
    expected = {b: [] for b in streams}
    for f in range(max(len(t) for t, _ in streams.values())):
        new = {}
        for b, (times, xyz) in streams.items():
            if f < len(times):
                h.send(b, xyz[f], stamp_ns(times[f]))
                new[b] = refs[b].push(xyz[f], stamp_ns(times[f]) / 1e9).frames > 0 and refs[b].ready
        for b in streams:
            if new.get(b):
                expected[b].append(refs[b].forecast(HORIZON, check_range=False))
        h.tick({b: len(e) for b, e in expected.items()})
    return expected


def assert_trajectories_equal(got: "list[MultiDOFJointTrajectory]", expected) -> None:
    joints = list(convmotion.joint_set("h36m17").joints)
    assert len(got) == len(expected) > 0
    for msg, f in zip(got, expected):
        assert msg.joint_names == joints
        assert msg.header.frame_id == "map"
        assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == pytest.approx(
            stamp_ns(f.first_time_s), abs=1000)  # 1 us: the node counts a body's time from its first stamp
        assert len(msg.points) == HORIZON
        xyz = np.array([[(t.translation.x, t.translation.y, t.translation.z) for t in p.transforms]
                        for p in msg.points])
        np.testing.assert_allclose(xyz, f.positions, atol=1e-5, rtol=0)
        assert [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points] == pytest.approx(
            0.04 * np.arange(HORIZON), abs=1e-9)
        assert all(t.rotation.w == 1 for p in msg.points for t in p.transforms)


def test_replayed_cmu_stream_publishes_the_librarys_forecast(harness, model, stream):
    h = harness()
    h.add_body("b1")  # found in the ROS graph as its topic appears
    expected = replay(h, {"b1": stream}, model)["b1"]
    assert_trajectories_equal(h.trajectories["b1"], expected)
    # 80 tracker frames at 30 Hz over 2.64 s -> 67 grid frames at 25 Hz, forecasts from the 10th.
    assert len(expected) == 58
    assert h.node.bodies["b1"].health.frames_resampled == 67
    # The markers: 5 drawn frames (every 5th of 25), each a sphere list and a line list of the 16 bones.
    h.spin_until(lambda: len(h.markers["b1"]) == len(expected))
    last = h.markers["b1"][-1].markers
    assert [m.type for m in last] == [Marker.SPHERE_LIST, Marker.LINE_LIST] * 5
    assert len(last[1].points) == 2 * len(skeleton_edges(convmotion.joint_set("h36m17"))) == 32
    assert last[0].points[LWRIST].x == pytest.approx(expected[-1].positions[0, LWRIST, 0], abs=1e-5)


def test_a_positions_model_publishes_the_librarys_forecast_in_the_trackers_joints(harness, stream):
    """The model docs/API.md recommends for a noisy tracker: the node runs the Human3.6M
    positions model (no angle solve) and publishes what its TrackerForecaster gives."""
    path = os.path.join(REPO, "weights", "h36m-xyz.safetensors")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", convmotion.ResearchLicenceWarning)
        xyz_model = convmotion.Model.load(path)
        h = harness(model=path)
    assert xyz_model.representation == "positions"
    h.add_body("b1")
    expected = replay(h, {"b1": stream}, xyz_model)["b1"]
    assert_trajectories_equal(h.trajectories["b1"], expected)
    assert len(expected) == 58  # ready after the same warm-up as the angle model


@pytest.mark.parametrize("name", ["h36m17", "coco17", "blazepose33", "azure_kinect32", "kinect_v2_25"])
def test_every_built_in_joint_sets_markers_draw_one_figure(name):
    """A tree over the set's joints: one bone fewer than joints, no joint left apart."""
    s = convmotion.joint_set(name)
    edges = skeleton_edges(s)
    assert len(edges) == len(s.joints) - 1
    part = list(range(len(s.joints)))

    def root(j: int) -> int:
        while part[j] != j:
            j = part[j]
        return j

    for a, b in edges:
        assert root(a) != root(b), f"{s.joints[a]}-{s.joints[b]} closes a loop"
        part[root(a)] = root(b)
    if name == "coco17":
        bones = {frozenset((s.joints[a], s.joints[b])) for a, b in edges}
        for pair in (("left_shoulder", "right_shoulder"), ("left_hip", "right_hip"), ("left_shoulder", "left_hip"),
                     ("nose", "left_eye"), ("left_hip", "left_knee")):
            assert frozenset(pair) in bones


def test_two_people_at_once_each_get_their_own_forecast(harness, model, stream):
    times, xyz = stream
    h = harness(threads=2)  # the two forecasts side by side
    h.add_body("b1")
    h.add_body("b2")
    # The second person 2 m to the left, turned half round, starting 0.3 s later.
    turn = np.array([[-1, 0, 0], [0, -1, 0], [0, 0, 1]], dtype=np.float32)
    other = (xyz[:50] @ turn.T + np.array([0, 2, 0], dtype=np.float32)).astype(np.float32)
    expected = replay(h, {"b1": (times[:50], xyz[:50]), "b2": (times[:50] + 0.3, other)}, model)
    assert_trajectories_equal(h.trajectories["b1"], expected["b1"])
    assert_trajectories_equal(h.trajectories["b2"], expected["b2"])
    assert not np.allclose(expected["b1"][-1].positions, expected["b2"][-1].positions, atol=0.5)


def test_a_person_silent_for_silence_s_ends_and_a_new_stream_starts_on_return(harness, stream):
    times, xyz = stream
    h = harness(silence_s=0.3)
    h.add_body("b1")
    for f in range(20):
        h.send("b1", xyz[f], stamp_ns(times[f]))
    h.tick({"b1": 1})
    time.sleep(0.35)
    h.node.tick()
    h.spin_until(lambda: h.statuses and h.statuses[-1].level == DiagnosticStatus.STALE)
    ended = h.statuses[-1]
    assert ended.hardware_id == "b1" and ended.message.startswith("ended: silent for ")
    assert float(ended.message.split()[3]) >= 0.3
    h.spin_until(lambda: h.markers["b1"][-1].markers[0].action == Marker.DELETEALL)
    assert h.node.bodies["b1"].tracker is None
    # Back 10 s later: a new person's stream, warming up again.
    h.send("b1", xyz[20], stamp_ns(times[20] + 10))
    assert h.node.bodies["b1"].tracker.frames_pushed == 1
    h.node.publish_diagnostics()
    h.spin_until(lambda: h.status("b1").message.startswith("warming up (1 of 10 frames)"))


def test_an_implausible_stream_is_reported_in_its_diagnostics(harness, stream):
    times, xyz = stream
    bad = xyz.copy()
    l_elbow = 12  # h36m17's LElbow: the forearm twice its length from frame 40
    bad[40:, LWRIST] = bad[40:, l_elbow] + 2 * (bad[40:, LWRIST] - bad[40:, l_elbow])
    h = harness()
    h.add_body("b1")
    for f in range(60):
        h.send("b1", bad[f], stamp_ns(times[f]))
    h.node.tick()
    h.node.publish_diagnostics()
    h.spin_until(lambda: any(s.hardware_id == "b1" for s in h.statuses))
    s = h.status("b1")
    v = values(s)
    assert s.level == DiagnosticStatus.WARN
    assert int(v["implausible frames"]) > 10 and "implausible frames" in s.message
    assert v["bones off"] == "LElbow-LWrist"
    assert v["diverged at frame"] == "" and v["bad messages"] == "0"


def test_a_diverged_stream_is_reported_in_its_diagnostics(harness, stream, model):
    times, xyz = stream
    # 20 cm noise on every coordinate: the fit (weighted by the measured noise, with the
    # model's pose prior) keeps the seed near the training data, so at the library's 50
    # standard deviations the forecast stays in range; at a stricter divergence_threshold of 2
    # it leaves it (its largest extent is 2.6: 3 was enough before the pose covariance). The
    # frame where it does is the library's own TrackerForecaster's, fed the same frames.
    noisy = xyz + np.random.default_rng(0).normal(0, 0.2, xyz.shape).astype(np.float32)
    threshold = 2.0
    own = convmotion.TrackerForecaster(model, "h36m17", units="m", up="z")
    for f in range(40):
        own.push(noisy[f], times[f])
    extent = model.normalized_extent(convmotion.Forecaster(model).forecast(own.solved_seed(), HORIZON))
    over = np.nonzero(extent > threshold)[0]
    assert len(over), "the noisy stream's forecast stays within 2 standard deviations: no divergence to report"
    assert extent.max() < convmotion.DIVERGENCE_THRESHOLD
    for body, params, expected in (("b0", {}, None), ("b1", {"divergence_threshold": threshold}, int(over[0]))):
        h = harness(**params)
        h.add_body(body)
        for f in range(40):
            h.send(body, noisy[f], stamp_ns(times[f]))
        h.tick({body: 1})
        h.node.publish_diagnostics()
        h.spin_until(lambda: any(s.hardware_id == body for s in h.statuses))
        s = h.status(body)
        assert s.level == DiagnosticStatus.WARN  # warming and implausible frames, diverged or not
        assert float(values(s)["fit rms (mm)"]) > 50
        if expected is None:
            assert "diverged" not in s.message and values(s)["diverged at frame"] == ""
        else:
            assert f"diverged (the forecast leaves the training range at frame {expected})" in s.message
            assert values(s)["diverged at frame"] == str(expected)


def test_bad_messages_give_a_diagnostic_and_a_log_line_and_the_node_goes_on(harness, stream, capfd):
    times, xyz = stream
    h = harness(frames=["map"])
    h.add_body("b1")
    for f in range(12):
        h.send("b1", xyz[f], stamp_ns(times[f]))
    last = stamp_ns(times[11])
    nan = np.full_like(xyz[12], np.nan)
    inf = xyz[12].copy()
    inf[3, 1] = np.inf
    cases = [
        (lambda: h.send("b1", xyz[12][:16], stamp_ns(times[12])), "16 poses, expected 17 (the joints of \"h36m17\")"),
        (lambda: h.send("b1", nan, stamp_ns(times[12])), "given"),
        (lambda: h.send("b1", inf, stamp_ns(times[12])), "not finite"),
        (lambda: h.send("b1", xyz[12], last - 1000), "is not after the previous message's"),
        (lambda: h.send("b1", xyz[12], last), "is not after the previous message's"),
        (lambda: h.send("b1", xyz[12], stamp_ns(times[12]), frame_id="odom"), "unknown frame 'odom' (expected map)"),
        (lambda: h.send("b1", xyz[12], stamp_ns(times[12]), frame_id=""), "unknown frame ''"),
    ]
    for k, (send, why) in enumerate(cases):
        n = len(h.statuses)
        send()
        h.spin_until(lambda: len(h.statuses) > n)
        s = h.statuses[-1]
        assert s.level == DiagnosticStatus.ERROR and s.hardware_id == "b1"
        assert why in values(s)["last bad message"], values(s)["last bad message"]
        assert values(s)["bad messages"] == str(k + 1)
    assert capfd.readouterr().err.count("body b1: message dropped: ") == len(cases)
    # The stream goes on from the last good frame.
    assert h.node.bodies["b1"].health.frames_in == 12
    for f in range(12, 20):
        h.send("b1", xyz[f], stamp_ns(times[f]))
    h.tick({"b1": 1})


def test_a_frame_changed_within_a_stream_is_dropped(harness, stream):
    times, xyz = stream
    h = harness()
    h.add_body("b1")
    h.send("b1", xyz[0], stamp_ns(times[0]), frame_id="map")
    h.send("b1", xyz[1], stamp_ns(times[1]), frame_id="odom")
    h.spin_until(lambda: h.statuses)
    assert values(h.statuses[-1])["last bad message"] == "frame 'odom' changed from 'map' within the stream"


def test_bad_parameters_are_one_line_errors():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        for name, value, why in [("units", "cm", "parameter units 'cm': must be 'm' or 'mm'"),
                                 ("joints", "h36m18", "h36m18"), ("horizon", 0, "parameter horizon 0"),
                                 ("input_reliability", "fast", "must be 'reliable' or 'best_effort'"),
                                 ("rate_hz", "fast", "parameter rate_hz 'fast': must be a number"),
                                 ("silence_s", 0, "parameter silence_s 0.0: must be more than 0")]:
            with pytest.raises(convmotion.Error, match=why):
                ForecastNode(context=context, parameter_overrides=[Parameter(name, value=value),
                                                                   Parameter("model", value=MODEL)])
    finally:
        rclpy.shutdown(context=context)


def test_the_command_says_a_bad_parameter_in_one_line_and_exits_2(capfd):
    from convmotion.ros import main
    assert main(["convmotion.ros", "--ros-args", "-p", "joints:=h36m18", "-p", f"model:={MODEL}"]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert err[-1].startswith("convmotion.ros: joint set \"h36m18\" is not known") and "Traceback" not in "".join(err)
