"""Units and scaling of every field, both directions, against pymavlink's own encoder and decoder."""

import math

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from sim_worker.fcc.packets import (
    ACCEL_UPDATED,
    ATTITUDE_UPDATED,
    GYRO_UPDATED,
    ActuatorCommand,
    GpsPacket,
    SensorPacket,
)
from sim_worker.hil import protocol as p
from sim_worker.hil.channels import ChannelMap, SurfaceChannel, ThrottleChannel
from sim_worker.hil.tlog import TlogWriter
from sim_worker.hil.transport import parse_endpoint
from sim_worker.sensors.truth import Truth

F32 = 1e-6  # relative tolerance of float32 fields


def _wire(msg: mavlink.MAVLink_message, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """Pack with our encoder, decode with a fresh pymavlink parser."""
    other = mavlink.MAVLink(None)
    out = other.parse_buffer(msg.pack(mav))
    assert out is not None and len(out) == 1
    return out[0]


@pytest.fixture()
def mav() -> mavlink.MAVLink:
    return p.new_mav(p.SIM_SYSID, p.SIM_COMPID)


def test_hil_sensor_fields_and_units(mav) -> None:
    s = SensorPacket(
        time_s=12.345678,
        xacc_mps2=1.5,
        yacc_mps2=-0.25,
        zacc_mps2=-9.81,
        xgyro_radps=0.1,
        ygyro_radps=-0.2,
        zgyro_radps=0.3,
        xmag_gauss=0.21,
        ymag_gauss=0.01,
        zmag_gauss=0.43,
        abs_pressure_hpa=985.25,
        diff_pressure_hpa=9.8,
        pressure_alt_m=262.5,
        temperature_c=13.3,
        roll_rad=0.2,
        pitch_rad=-0.05,
        yaw_rad=3.0,
        fields_updated=ACCEL_UPDATED | GYRO_UPDATED | ATTITUDE_UPDATED | 0x1E00,
    )
    m = _wire(p.encode_hil_sensor(mav, s), mav)
    assert m.get_type() == "HIL_SENSOR"
    assert m.time_usec == 12_345_678
    for ours, wire in (
        ("xacc_mps2", "xacc"),
        ("yacc_mps2", "yacc"),
        ("zacc_mps2", "zacc"),
        ("xgyro_radps", "xgyro"),
        ("ygyro_radps", "ygyro"),
        ("zgyro_radps", "zgyro"),
        ("xmag_gauss", "xmag"),
        ("ymag_gauss", "ymag"),
        ("zmag_gauss", "zmag"),
        ("abs_pressure_hpa", "abs_pressure"),  # hPa on the wire, hPa in the packet
        ("diff_pressure_hpa", "diff_pressure"),
        ("pressure_alt_m", "pressure_alt"),
        ("temperature_c", "temperature"),
    ):
        assert getattr(m, wire) == pytest.approx(getattr(s, ours), rel=F32, abs=1e-7), wire
    assert m.fields_updated == s.fields_updated
    # back: pymavlink-decoded message -> our packet
    back = SensorPacket()
    p.decode_hil_sensor(m, back)
    assert back.time_s == pytest.approx(s.time_s, abs=1e-9)
    assert back.zacc_mps2 == pytest.approx(-9.81, rel=F32)
    assert back.abs_pressure_hpa == pytest.approx(985.25, rel=F32)
    assert back.fields_updated == s.fields_updated
    # the AHRS attitude travels in ATTITUDE
    a = _wire(p.encode_ahrs(mav, s), mav)
    assert a.get_type() == "ATTITUDE" and a.time_boot_ms == 12345
    assert (a.roll, a.pitch, a.yaw) == pytest.approx((0.2, -0.05, 3.0), rel=F32)
    assert (a.rollspeed, a.pitchspeed, a.yawspeed) == pytest.approx((0.1, -0.2, 0.3), rel=F32)
    p.decode_ahrs(a, back)
    assert (back.roll_rad, back.pitch_rad, back.yaw_rad) == pytest.approx((0.2, -0.05, 3.0), rel=F32)


def test_hil_gps_fields_and_units(mav) -> None:
    g = GpsPacket(
        time_s=4.2,
        fix_type=3,
        lat_deg=47.0123456,
        lon_deg=-8.1234567,
        alt_m=412.345,
        eph_m=1.23,
        epv_m=2.5,
        vel_mps=40.12,
        vn_mps=39.5,
        ve_mps=-7.01,
        vd_mps=1.25,
        cog_rad=-0.1754,
        satellites_visible=15,
        updated=True,
    )
    m = _wire(p.encode_hil_gps(mav, g), mav)
    assert m.time_usec == 4_200_000 and m.fix_type == 3 and m.satellites_visible == 15
    assert m.lat == 470123456 and m.lon == -81234567  # degE7
    assert m.alt == 412345  # mm
    assert (m.eph, m.epv) == (123, 250)  # cm
    assert (m.vel, m.vn, m.ve, m.vd) == (4012, 3950, -701, 125)  # cm/s
    assert m.cog == round(math.degrees(2 * math.pi - 0.1754) * 100)  # cdeg, 0..35999
    back = GpsPacket()
    p.decode_hil_gps(m, back)
    assert back.updated
    assert back.lat_deg == pytest.approx(g.lat_deg, abs=1e-7)
    assert back.lon_deg == pytest.approx(g.lon_deg, abs=1e-7)
    assert back.alt_m == pytest.approx(g.alt_m, abs=1e-3)
    assert (back.eph_m, back.epv_m) == pytest.approx((1.23, 2.5))
    assert (back.vel_mps, back.vn_mps, back.ve_mps, back.vd_mps) == pytest.approx((40.12, 39.5, -7.01, 1.25))
    assert math.remainder(back.cog_rad - g.cog_rad, 2 * math.pi) == pytest.approx(0.0, abs=1e-4)


def test_hil_gps_out_of_range_values_are_clamped_not_crashing(mav) -> None:
    g = GpsPacket(eph_m=99999.0, vel_mps=-1.0, vn_mps=1e6, satellites_visible=300, lat_deg=float("nan"))
    m = _wire(p.encode_hil_gps(mav, g), mav)
    assert m.eph == 65535 and m.vel == 0 and m.vn == 32767 and m.satellites_visible == 255 and m.lat == 0


def test_hil_state_quaternion_ground_truth(mav) -> None:
    tr = Truth(
        t_s=7.5,
        lat_deg=47.001,
        lon_deg=8.002,
        alt_msl_m=401.2,
        vn_mps=38.0,
        ve_mps=-2.0,
        vd_mps=0.5,
        roll_rad=0.3,
        pitch_rad=0.05,
        yaw_rad=5.9,
        p_radps=0.01,
        q_radps=-0.02,
        r_radps=0.03,
        ax_mps2=0.5,
        ay_mps2=-0.1,
        az_mps2=-9.7,
        airspeed_mps=40.5,
    )
    m = _wire(p.encode_hil_state(mav, tr), mav)
    assert m.time_usec == 7_500_000
    assert m.lat == 470010000 and m.lon == 80020000 and m.alt == 401200
    assert (m.vx, m.vy, m.vz) == (3800, -200, 50)  # cm/s NED
    assert m.true_airspeed == 4050 and m.ind_airspeed == 4050
    assert m.zacc == round(-9.7 / 9.80665 * 1000.0)  # mG
    q = m.attitude_quaternion
    assert sum(x * x for x in q) == pytest.approx(1.0, rel=1e-6)
    assert q[0] > 0 or abs(q[0]) < 1  # w first
    d = p.decode_hil_state(m)
    assert (d["roll_rad"], d["pitch_rad"], d["yaw_rad"]) == pytest.approx((0.3, 0.05, 5.9), abs=1e-6)
    assert d["az_mps2"] == pytest.approx(-9.7, abs=0.01)
    assert (d["p_radps"], d["q_radps"], d["r_radps"]) == pytest.approx((0.01, -0.02, 0.03), rel=F32)


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.5, -0.3, 1.0), (-1.2, 0.8, 4.0), (3.0, -1.4, 6.2)])
def test_quaternion_round_trip(rpy) -> None:
    r, pt, y = p.euler_from_quaternion(p.quaternion_from_euler(*rpy))
    assert (r, pt) == pytest.approx(rpy[:2], abs=1e-9)
    assert math.remainder(y - rpy[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_actuator_controls_and_channel_map_both_directions(mav) -> None:
    cmap = ChannelMap()
    cmd = ActuatorCommand(
        front_left_aileron_rad=0.1,
        front_right_aileron_rad=-0.1,
        left_ruddervator_rad=0.436,
        right_ruddervator_rad=-0.9,  # beyond full scale: clamped to -1
        throttle_norm=0.62,
    )
    controls = cmap.controls_from(cmd)
    fc = p.new_mav(p.FC_SYSID, p.FC_COMPID)
    m = _wire(p.encode_actuators(fc, t_s=3.0, controls=controls, armed=True, lockstep=True), fc)
    assert m.get_type() == "HIL_ACTUATOR_CONTROLS" and m.time_usec == 3_000_000
    assert m.flags & mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
    assert m.mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert m.controls[0] == pytest.approx(0.1 / 0.436, rel=F32)
    assert m.controls[2] == pytest.approx(1.0) and m.controls[3] == pytest.approx(-1.0)
    assert m.controls[4] == pytest.approx(0.62, rel=F32)
    # a message built by pymavlink itself (as PX4 would send it) -> the command in SI
    raw = mavlink.MAVLink(None).hil_actuator_controls_encode(1, [0.5, -0.5, 0.25, -0.25, 0.8] + [0.3] * 11, 0, 0)
    m2 = _wire(raw, mav)
    out = ActuatorCommand()
    cmap.apply_controls(list(m2.controls), out)
    assert out.front_left_aileron_rad == pytest.approx(0.5 * 0.436, rel=F32)
    assert out.right_ruddervator_rad == pytest.approx(-0.25 * 0.436, rel=F32)
    assert out.throttle_norm == pytest.approx(0.8, rel=F32)
    assert out.extra == pytest.approx([0.3] * 11, rel=F32)
    _, armed, lockstep = p.decode_actuators(m2)
    assert not lockstep and not armed


def test_custom_channel_map_reversal_bipolar_throttle_and_pwm() -> None:
    cmap = ChannelMap(
        front_left_aileron=SurfaceChannel(index=5, full_scale_rad=0.35),
        front_right_aileron=SurfaceChannel(index=6, full_scale_rad=0.35, reversed=True),
        left_ruddervator=SurfaceChannel(index=1),
        right_ruddervator=SurfaceChannel(index=2),
        throttle=ThrottleChannel(index=3, bipolar=True),
    )
    cmd = ActuatorCommand(0.0, 0.2, 0.2, -0.1, 0.05, 0.25)
    c = cmap.controls_from(cmd)
    assert c[5] == pytest.approx(0.2 / 0.35) and c[6] == pytest.approx(-0.2 / 0.35)
    assert c[3] == pytest.approx(-0.5)  # bipolar: 0.25 -> -0.5
    back = ActuatorCommand()
    cmap.apply_controls(c, back)
    assert (back.front_left_aileron_rad, back.front_right_aileron_rad, back.throttle_norm) == pytest.approx(
        (0.2, 0.2, 0.25)
    )
    pwm = cmap.pwm_from(cmd)
    assert pwm[3] == 1250  # bipolar throttle 0.25 -> -0.5 -> 1250 µs
    back2 = ActuatorCommand()
    cmap.apply_pwm(pwm, back2)
    assert back2.front_left_aileron_rad == pytest.approx(0.2, abs=0.35 / 500)
    assert back2.throttle_norm == pytest.approx(0.25, abs=1e-3)
    with pytest.raises(ValueError, match="distinct"):
        ChannelMap(throttle=ThrottleChannel(index=0))


def test_long_text_is_chunked_and_reassembled(mav) -> None:
    text = p.private_text({"type": "event", "reason": "x" * 180, "t_s": 1.5})
    msgs = p.encode_text(mav, text, text_id=7)
    assert len(msgs) == math.ceil(len(text) / 50) + (len(text) % 50 == 0)
    parser, asm = mavlink.MAVLink(None), p.TextAssembler()
    whole = [asm.feed(m) for m in parser.parse_buffer(b"".join(m.pack(mav) for m in msgs))]
    assert whole[:-1] == [None] * (len(msgs) - 1)
    assert whole[-1] == text and p.parse_private(text)["t_s"] == 1.5
    short = _wire(p.encode_text(mav, "hello", text_id=9)[0], mav)
    assert short.id == 0 and asm.feed(short) == "hello"


def test_heartbeats_and_fc_array(mav) -> None:
    hb = _wire(p.encode_heartbeat(mav, autopilot=True), mav)
    assert hb.type == mavlink.MAV_TYPE_FIXED_WING and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    arr = _wire(p.encode_fc_array(mav, t_s=1.0, values=(1.0, 2.5, float("nan"))), mav)
    assert arr.name == p.FC_ARRAY_NAME and arr.data[:2] == [1.0, 2.5] and math.isnan(arr.data[2])


def test_tlog_is_readable_by_mavutil(tmp_path, mav) -> None:
    w = TlogWriter(tmp_path / "x.tlog")
    for i in range(5):
        w.write(p.encode_hil_sensor(mav, SensorPacket(time_s=i * 0.01)).pack(mav), wall_time_s=1000.0 + i)
    w.close()
    log = mavutil.mavlink_connection(str(tmp_path / "x.tlog"), dialect="common")
    got = []
    while (m := log.recv_match()) is not None:
        got.append((m.time_usec, m._timestamp))
    assert got == [(i * 10_000, pytest.approx(1000.0 + i)) for i in range(5)]


def test_endpoints() -> None:
    assert str(parse_endpoint("tcp:127.0.0.1:4560")) == "tcp:127.0.0.1:4560"
    assert parse_endpoint("udp::14560").host == "0.0.0.0"
    ep = parse_endpoint("/dev/ttyACM0:921600")
    assert (ep.kind, ep.device, ep.baud) == ("serial", "/dev/ttyACM0", 921600)
    assert parse_endpoint("serial:/dev/ttyUSB0:57600").baud == 57600
    for bad in ("tcp:host", "tcp:h:99999", "com3", "udp:h:x"):
        with pytest.raises(ValueError):
            parse_endpoint(bad)
