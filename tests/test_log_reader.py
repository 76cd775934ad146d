"""Tests of the log loader (ca_biped.logs.reader): exact round trip, salvage, bad input."""

from __future__ import annotations

import io
import random
import struct
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer
from support.fake_ca import SUB_PHASES, FakeCA

from ca_biped.control.interface import ControllerTelemetry, PoseHoldController
from ca_biped.exceptions import LogFormatError
from ca_biped.logs.reader import (
    BASE_STATE_COLUMNS,
    NEEDED_TOPICS,
    SalvageWarning,
    list_logs,
    load_log,
    read_attachment,
)
from ca_biped.logs.writer import PROFILE, RolloutLogWriter, active_path_for, encode_metadata
from ca_biped.run.rollout import RolloutOptions, run_rollout
from ca_biped.sim.model import default_model_path
from ca_biped.sim.simulation import Push, Simulation

INTERVAL = 3  # control ticks per sample at the default 100 Hz request on a 250 Hz controller


class Spy(PoseHoldController):
    """PoseHold that records, at each update, everything the log should contain."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: dict[int, dict[str, Any]] = {}

    def update(self, sim: Simulation) -> None:
        super().update(sim)
        d = sim.data
        contacts = sim.foot_contacts()
        self.rows[sim.step_count] = {
            "qpos": d.qpos.copy(),
            "qvel": d.qvel.copy(),
            "joints": sim.joint_angles(),
            "joint_velocities": sim.joint_velocities(),
            "torque": sim.applied_torques(),
            "base": np.array(sim.base_state()),
            "normal": contacts.normal_n.copy(),
            "tangential": contacts.tangential_n.copy(),
            "contact": contacts.in_contact.copy(),
            "com": sim.com_position(),
            "com_vel": sim.com_velocity(),
            "telemetry": self.telemetry(),
        }


@pytest.fixture(scope="module")
def spied(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Spy]:
    spy = Spy()
    path = tmp_path_factory.mktemp("rt") / "rt.mcap"
    run_rollout(RolloutOptions(duration_s=2.5, push=Push(60.0, 0.5, 0.1), log_path=path), spy)
    return path, spy


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("fin") / "fin.mcap"
    run_rollout(RolloutOptions(duration_s=3.0, push=Push(50.0, 1.0, 0.1), log_path=path))
    return path


# ----------------------------------------------------------------------------- round trip


def test_loaded_arrays_equal_what_was_simulated_to_the_bit(spied: tuple[Path, Spy]) -> None:
    path, spy = spied
    log = load_log(path)
    assert log.finished and log.result is not None
    steps = sorted(spy.rows)[::INTERVAL]
    assert log.step.tolist() == steps
    assert np.array_equal(log.time_s, np.array(steps) / 1000.0)
    rows = [spy.rows[s] for s in steps]

    def stack(key: str) -> np.ndarray:
        return np.array([r[key] for r in rows])

    assert np.array_equal(log.qpos, stack("qpos"))
    assert np.array_equal(log.qvel, stack("qvel"))
    assert np.array_equal(log.joint_positions, stack("joints"))
    assert np.array_equal(log.joint_velocities, stack("joint_velocities"))
    assert np.array_equal(log.joint_torques, stack("torque"))
    assert np.array_equal(log.base_state, stack("base"))
    assert np.array_equal(log.foot_normal_force, stack("normal"))
    assert np.array_equal(log.foot_tangential_force, stack("tangential"))
    assert np.array_equal(log.foot_in_contact, stack("contact"))
    assert np.array_equal(log.com_position, stack("com"))
    assert np.array_equal(log.com_velocity, stack("com_vel"))
    telemetry: list[ControllerTelemetry] = [r["telemetry"] for r in rows]
    assert np.array_equal(log.reference, np.array([t.reference_rad for t in telemetry]))
    assert np.array_equal(log.pd_error, np.array([t.pd_error_rad for t in telemetry]))
    assert log.qpos.dtype == np.float64 and log.foot_in_contact.dtype == bool
    assert BASE_STATE_COLUMNS[1] == "z"
    # Bit for bit, not just equal (equality would not tell -0.0 from 0.0).
    assert log.qpos.tobytes() == stack("qpos").tobytes()
    assert log.joint_torques.tobytes() == stack("torque").tobytes()
    assert log.foot_tangential_force.tobytes() == stack("tangential").tobytes()
    assert log.com_velocity.tobytes() == stack("com_vel").tobytes()
    assert log.run["log_format"] == 2


def test_metadata_counts_and_codes_without_a_ca(spied: tuple[Path, Spy]) -> None:
    path, _ = spied
    log = load_log(path)
    assert log.run["seed"] == 0
    assert log.run["push"] == {"force_n": 60.0, "start_s": 0.5, "duration_s": 0.1}
    assert log.result is not None and log.result["termination"] == "completed"
    assert log.termination == "completed"
    assert log.attachments == ("biped.xml", "controller_config.json")
    assert log.message_counts["/robot_state"] == log.n_samples
    assert log.joint_names == tuple(Simulation().joint_names)
    assert log.ca_code.shape == (log.n_samples, 2)
    assert (log.ca_code == -1).all() and (log.predicted_code == -1).all()
    assert log.phase_time_s.shape == (0,) and log.transitions.shape == (0,)


def test_arrays_are_read_only(finished: Path) -> None:
    log = load_log(finished)
    with pytest.raises(ValueError):
        log.qpos[0, 0] = 1.0


def test_phase_codes_follow_the_last_phase_message(tmp_path: Path) -> None:
    path = tmp_path / "ca.mcap"
    run_rollout(RolloutOptions(duration_s=1.2, log_path=path), FakeCA(left_leg=0))
    log = load_log(path)
    assert len(log.phase_time_s) == 1 + 11  # first tick + a change every 25 ticks
    assert len(log.transitions) == 11
    t = log.transitions[0]
    assert (t["leg"], t["from_code"], t["to_code"], t["cause"]) == ("left", 0, 1, "clock")
    assert log.transitions["predicted_code"][2] == -1  # None in the record: to_code 3
    assert log.transitions["note"][2] == "no prediction" and log.transitions["note"][0] == ""
    # Every sample carries the code of the last phase message at or before it.
    for i, ts in enumerate(log.time_s):
        k = np.searchsorted(log.phase_time_s, ts, side="right") - 1
        assert log.ca_code[i, 0] == log.phase_code[k, 0]
        assert log.ca_code[i, 1] == 12
    assert log.ca_code[0, 0] == 0 and log.ca_code[-1, 0] == 11 % 8
    assert SUB_PHASES[log.ca_code[-1, 0]] == "TSt"


def test_read_attachment(finished: Path) -> None:
    assert read_attachment(finished, "biped.xml") == default_model_path().read_bytes()
    assert orjson.loads(read_attachment(finished, "controller_config.json"))["controller"]
    with pytest.raises(LogFormatError, match="no attachment 'nope'"):
        read_attachment(finished, "nope")


def _format1_log(path: Path, n: int) -> dict[str, np.ndarray]:
    """A log as format 1 wrote it (every channel JSON), with known values; returns them."""
    rng = np.random.default_rng(3)
    values = {
        "qpos": rng.standard_normal((n, 9)),
        "qvel": rng.standard_normal((n, 9)),
        "reference": rng.standard_normal((n, 6)),
        "pd_error": rng.standard_normal((n, 6)),
        "torque": rng.standard_normal((n, 6)),
        "base": rng.standard_normal((n, 6)),
        "normal": rng.standard_normal((n, 2)),
        "tangential": rng.standard_normal((n, 2)),
        "com": rng.standard_normal((n, 4)),
    }
    values["qpos"][0, 0] = -0.0
    run = {
        "log_format": 1,
        "seed": 5,
        "qpos_order": [f"q{i}" for i in range(9)],
        "qvel_order": [f"v{i}" for i in range(9)],
    }
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile=PROFILE, library="format 1")
        schema = w.register_schema("x", "jsonschema", b"{}")
        channels = {t: w.register_channel(t, "json", schema) for t in NEEDED_TOPICS}
        w.add_metadata("run", encode_metadata(run))
        for i in range(n):
            ns = 12_000_000 * i
            feet = {
                side: {
                    "normal_force": float(values["normal"][i, k]),
                    "tangential_force": float(values["tangential"][i, k]),
                    "in_contact": bool(values["normal"][i, k] > 0),
                }
                for k, side in enumerate(("left", "right"))
            }
            state = {
                "timestamp": {"sec": ns // 10**9, "nsec": ns % 10**9},
                "step": 12 * i,
                "base": dict(zip(BASE_STATE_COLUMNS, values["base"][i].tolist(), strict=True)),
                "qpos": values["qpos"][i].tolist(),
                "qvel": values["qvel"][i].tolist(),
                "joints": {
                    "position": values["qpos"][i, 3:].tolist(),
                    "velocity": values["qvel"][i, 3:].tolist(),
                    "torque": values["torque"][i].tolist(),
                    "reference": values["reference"][i].tolist(),
                    "pd_error": values["pd_error"][i].tolist(),
                },
                "feet": feet,
                "com": dict(zip(("x", "z", "vx", "vz"), values["com"][i].tolist(), strict=True)),
            }
            w.add_message(channels["/robot_state"], ns, orjson.dumps(state), ns, i)
        w.finish()
    return values


def test_a_format_1_log_is_still_read(tmp_path: Path) -> None:
    path = tmp_path / "v1.mcap"
    values = _format1_log(path, 20)
    log = load_log(path)
    assert log.run["log_format"] == 1 and log.n_samples == 20
    assert log.step.tolist() == [12 * i for i in range(20)]
    assert log.qpos.tobytes() == values["qpos"].tobytes()  # -0.0 included
    assert log.joint_positions.tobytes() == values["qpos"][:, 3:].tobytes()
    assert log.joint_torques.tobytes() == values["torque"].tobytes()
    assert log.pd_error.tobytes() == values["pd_error"].tobytes()
    assert log.base_state.tobytes() == values["base"].tobytes()
    assert log.foot_tangential_force.tobytes() == values["tangential"].tobytes()
    assert np.array_equal(log.foot_in_contact, values["normal"] > 0)
    assert log.com_velocity.tobytes() == values["com"][:, 2:].tobytes()


def test_a_log_of_a_newer_format_is_refused_naming_its_version(tmp_path: Path) -> None:
    meta = encode_metadata({"log_format": 99})
    p = _foreign_mcap(tmp_path / "new.mcap", PROFILE, meta, list(NEEDED_TOPICS))
    with pytest.raises(LogFormatError, match=r"log format version 99 .*\(1, 2\)"):
        load_log(p)


@pytest.mark.sim
def test_a_robot_state_of_another_layout_is_a_format_error(tmp_path: Path) -> None:
    """A protobuf /robot_state that is not what the writer writes (here: qpos of another
    length than the run metadata says) is named, not misread."""
    path = tmp_path / "rt.mcap"
    run_rollout(RolloutOptions(duration_s=0.1, log_path=path), PoseHoldController())
    meta = encode_metadata({"log_format": 2, "qpos_order": ["a"] * 8, "qvel_order": ["b"] * 9})
    with open(path, "rb") as f:
        reader = make_reader(f)
        messages = [
            (channel.topic, message)
            for _, channel, message in reader.iter_messages(topics=list(NEEDED_TOPICS))
        ]
    bad = tmp_path / "bad_layout.mcap"
    with open(bad, "wb") as f:
        w = Writer(f)
        w.start(profile=PROFILE, library="test")
        schema = w.register_schema("ca_biped.RobotState", "protobuf", b"")
        channels = {t: w.register_channel(t, "protobuf", schema) for t in NEEDED_TOPICS}
        w.add_metadata("run", meta)
        for topic, message in messages:
            w.add_message(channels[topic], message.log_time, message.data, message.log_time)
        w.finish()
    wrong = r"/robot_state: message 0 is not a ca_biped\.RobotState message.*qpos 8"
    with pytest.raises(LogFormatError, match=wrong):
        load_log(bad)


# ----------------------------------------------------------------------------- salvage


def _robot_state_counts_in_complete_chunks(data: bytes, cut: int) -> int:
    """/robot_state messages in chunks that end before ``cut``, found with mcap's reader."""
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert summary is not None
    channel = next(c.id for c in summary.channels.values() if c.topic == "/robot_state")
    count = 0
    for index in summary.chunk_indexes:
        if index.chunk_start_offset + index.chunk_length > cut:
            continue
        record = data[index.chunk_start_offset : index.chunk_start_offset + index.chunk_length]
        chunk = next(StreamReader(io.BytesIO(record), skip_magic=True, emit_chunks=True).records)
        assert isinstance(chunk, Chunk)
        count += sum(getattr(r, "channel_id", None) == channel for r in breakup_chunk(chunk))
    return count


def _data_section(data: bytes) -> tuple[int, int]:
    """Byte range from the first chunk to the end of the last one."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None
    chunks = summary.chunk_indexes
    return chunks[0].chunk_start_offset, chunks[-1].chunk_start_offset + chunks[-1].chunk_length


def test_truncated_logs_are_salvaged_up_to_the_last_complete_chunk(
    finished: Path, tmp_path: Path
) -> None:
    data = finished.read_bytes()
    full = load_log(finished)
    first, last = _data_section(data)
    rng = random.Random(1234)
    cuts = [*sorted(rng.randrange(first, len(data) - 1) for _ in range(5)), last, first + 1]
    for cut in cuts:
        cut_path = tmp_path / f"cut{cut}.mcap"
        cut_path.write_bytes(data[:cut])
        with pytest.warns(SalvageWarning, match="recovered"):
            log = load_log(cut_path)
        expected = _robot_state_counts_in_complete_chunks(data, cut)
        assert log.n_samples == expected, cut
        assert not log.finished
        assert np.array_equal(log.qpos, full.qpos[:expected])
        assert np.array_equal(log.step, full.step[:expected])
        assert log.run == full.run
        # The result record follows the last chunk: only a cut after it keeps it.
        if log.result is not None:
            assert log.result == full.result


def _header_end(data: bytes) -> int:
    (length,) = struct.unpack_from("<Q", data, 8 + 1)  # magic, opcode, record length
    return 8 + 9 + length


def test_a_cut_before_the_first_chunk_gives_an_empty_log(finished: Path, tmp_path: Path) -> None:
    data = finished.read_bytes()
    first, _ = _data_section(data)
    head = _header_end(data)
    for cut in (head, head + 5, first // 2, first):
        p = tmp_path / f"early{cut}.mcap"
        p.write_bytes(data[:cut])
        with pytest.warns(SalvageWarning):
            log = load_log(p)
        assert log.n_samples == 0
        assert log.qpos.shape == (0, 9) and log.joint_positions.shape == (0, 6)


@pytest.mark.parametrize("fraction", [0.0, 0.2, 0.5, 0.8, 0.95, 0.999])
def test_a_cut_inside_the_magic_or_header_is_a_format_error(
    finished: Path, tmp_path: Path, fraction: float
) -> None:
    data = finished.read_bytes()
    cut = int(fraction * _header_end(data))
    p = tmp_path / "head.mcap"
    p.write_bytes(data[:cut])
    with pytest.raises(LogFormatError, match=str(p)):
        load_log(p)


def test_an_active_file_is_read_in_salvage_mode(tmp_path: Path) -> None:
    sim = Simulation()
    controller = PoseHoldController()
    controller.reset(sim, np.random.default_rng(0))
    writer = RolloutLogWriter(tmp_path / "live.mcap", sim)
    writer.start({"seed": 7})
    for _ in range(10):
        controller.update(sim)
        writer.log_state(sim, controller.telemetry())
        sim.step(4)
    writer.flush()
    for _ in range(5):  # these stay in the open chunk: lost in a crash
        writer.log_state(sim, controller.telemetry())
        sim.step(4)
    with pytest.warns(SalvageWarning, match="10 messages|recovered"):
        log = load_log(active_path_for(tmp_path / "live.mcap"))
    assert log.n_samples == 10
    assert log.result is None and log.termination == "unfinished"
    assert log.run["seed"] == 7
    writer.abort()


def test_a_log_without_summary_is_salvaged(finished: Path, tmp_path: Path) -> None:
    data = finished.read_bytes()
    p = tmp_path / "nosummary.mcap"
    p.write_bytes(data[:-8] + b"NOTMAGIC")  # damaged trailing magic
    with pytest.warns(SalvageWarning):
        log = load_log(p)
    assert log.n_samples == load_log(finished).n_samples
    assert log.result is not None  # the result record precedes the summary


def test_a_damaged_chunk_ends_the_salvage_before_it(finished: Path, tmp_path: Path) -> None:
    data = bytearray(finished.read_bytes())
    summary = make_reader(io.BytesIO(bytes(data))).get_summary()
    assert summary is not None
    second = summary.chunk_indexes[1]
    middle = second.chunk_start_offset + second.chunk_length // 2
    data[middle : middle + 16] = b"\x00" * 16  # corrupt the compressed data
    p = tmp_path / "damaged.mcap.active"
    p.write_bytes(bytes(data))
    with pytest.warns(SalvageWarning, match="damaged record"):
        log = load_log(p)
    assert log.n_samples == _robot_state_counts_in_complete_chunks(
        bytes(data), second.chunk_start_offset
    )


# ----------------------------------------------------------------------------- bad input


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="no such file"):
        load_log(tmp_path / "nope.mcap")


def test_a_directory_is_not_a_log(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="not a regular file"):
        load_log(tmp_path)


def test_a_non_mcap_file(tmp_path: Path) -> None:
    p = tmp_path / "text.mcap"
    p.write_text("hello, I am not an MCAP file\n" * 10)
    with pytest.raises(LogFormatError, match="not an MCAP file"):
        load_log(p)


def _foreign_mcap(path: Path, profile: str, metadata: dict | None, topics: list[str]) -> Path:
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile=profile, library="test")
        schema = w.register_schema("x", "jsonschema", b"{}")
        for topic in topics:
            channel = w.register_channel(topic, "json", schema)
            w.add_message(channel, 0, b"{}", 0)
        if metadata is not None:
            w.add_metadata("run", metadata)
        w.finish()
    return path


def test_an_mcap_file_of_another_kind(tmp_path: Path) -> None:
    p = _foreign_mcap(tmp_path / "other.mcap", "ros2", None, ["/chatter"])
    with pytest.raises(LogFormatError, match=r"not a ca-biped rollout log.*profile"):
        load_log(p)
    # Unfinished foreign files are rejected the same way.
    cut = tmp_path / "other_cut.mcap"
    cut.write_bytes(p.read_bytes()[:-30])
    with pytest.raises(LogFormatError, match="profile"):
        load_log(cut)


def test_an_mcap_file_without_run_metadata(tmp_path: Path) -> None:
    p = _foreign_mcap(tmp_path / "norun.mcap", PROFILE, None, list(NEEDED_TOPICS))
    with pytest.raises(LogFormatError, match="no 'run' metadata"):
        load_log(p)


def test_a_log_without_a_needed_channel(tmp_path: Path) -> None:
    meta = encode_metadata({"seed": 0})
    p = _foreign_mcap(tmp_path / "partial.mcap", PROFILE, meta, ["/tf", "/robot_state"])
    with pytest.raises(LogFormatError, match=r"missing channel\(s\) /ca/phase, /ca/transitions"):
        load_log(p)


def test_a_malformed_message_is_a_format_error(tmp_path: Path) -> None:
    meta = encode_metadata({"seed": 0})
    p = _foreign_mcap(tmp_path / "bad.mcap", PROFILE, meta, list(NEEDED_TOPICS))
    with pytest.raises(LogFormatError, match="/robot_state message 0"):
        load_log(p)


# ----------------------------------------------------------------------------- listing


def test_list_logs(finished: Path, tmp_path: Path) -> None:
    folder = tmp_path / "logs"
    folder.mkdir()
    (folder / "b_done.mcap").write_bytes(finished.read_bytes())
    data = finished.read_bytes()
    (folder / "a_live.mcap.active").write_bytes(data[: len(data) // 2])
    (folder / "c_junk.mcap").write_text("junk")
    (folder / "notes.txt").write_text("ignored")
    rows = list_logs(folder)
    assert [r.path.name for r in rows] == ["a_live.mcap.active", "b_done.mcap", "c_junk.mcap"]
    live, done, junk = rows
    assert live.status == "unfinished" and live.result is None
    assert live.run["seed"] == 0 and live.run["controller"] == "ca_walking"
    assert done.status == "completed" and done.result is not None
    assert done.result["duration_s"] == pytest.approx(3.0)
    assert done.size_bytes == len(data)
    assert done.run == {
        "seed": 0,
        "slope_deg": 0.0,
        "speed_class": "Free",
        "duration_s": 3.0,
        "push": {"force_n": 50.0, "start_s": 1.0, "duration_s": 0.1},
        "controller": "ca_walking",
    }
    assert junk.status == "invalid" and "not an MCAP file" in junk.problem


def test_list_logs_needs_a_directory(tmp_path: Path) -> None:
    with pytest.raises(NotADirectoryError):
        list_logs(tmp_path / "missing")


def test_listing_does_not_warn(finished: Path, tmp_path: Path) -> None:
    data = finished.read_bytes()
    (tmp_path / "x.mcap.active").write_bytes(data[: len(data) // 3])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        (row,) = list_logs(tmp_path)
    assert row.status == "unfinished"
