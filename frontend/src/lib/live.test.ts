import { describe, expect, it } from "vitest";
import { appendFrames, modeBands, newBuffers, noteEvent } from "./live";
import type { LiveFrame } from "../api/client";

const f = (t: number, extra: Partial<LiveFrame> = {}): LiveFrame => ({
  type: "frame", run_id: 1, sent_at: 0, lat_deg: 47, lon_deg: 8,
  t_s: t, phase: "level", mode: "nominal", north_m: t, east_m: 0, alt_m: 100, alt_agl_m: 100,
  roll_rad: Math.PI / 18, pitch_rad: 0, yaw_rad: 0, p_radps: 0, q_radps: 0, r_radps: 0,
  airspeed_mps: 40, groundspeed_mps: 40, climb_rate_mps: 0, vn_mps: 40, ve_mps: 0, vd_mps: 0, throttle_norm: 0.5,
  servo_pos_rad: { front_left_aileron: 0.1 }, gps_satellites: 15, gps_fix_type: 3, active_faults: [], ...extra,
});

describe("live buffers", () => {
  it("converts to display units and notes fault onsets and mode changes", () => {
    const b = newBuffers();
    appendFrames(b, [f(1), f(2, { active_faults: ["imu.bias"] }), f(3, { active_faults: ["imu.bias"], mode: "imu_hold" })]);
    expect(b.cols.t).toEqual([1, 2, 3]);
    expect(b.cols.roll[0]).toBeCloseTo(10);
    expect(b.cols.throttle[0]).toBe(50);
    // the map's columns: a frame without a GPS fix or an estimate holds NaN there (a gap in the track)
    expect(b.cols.lat).toEqual([47, 47, 47]);
    expect(b.cols.gps_lat.every(Number.isNaN)).toBe(true);
    appendFrames(b, [f(4, { gps_lat_deg: 47.001, gps_lon_deg: 8.002, nav_north_m: 3.5, nav_east_m: -1 })]);
    expect([b.cols.gps_lat[3], b.cols.gps_lon[3], b.cols.nav_north[3], b.cols.nav_east[3]]).toEqual([47.001, 8.002, 3.5, -1]);
    expect(b.faultMarks).toEqual([{ t: 2, label: "imu.bias" }]);
    noteEvent(b, { type: "event", run_id: 1, sent_at: 0, t_s: 2.1, kind: "fault_onset", name: "imu.bias", reason: "" });
    expect(b.faultMarks).toHaveLength(1);
    // the online detector's detection: a marker of its own, not a fault mark
    noteEvent(b, { type: "event", run_id: 1, sent_at: 0, t_s: 2.5, kind: "diagnosis", name: "fault_detected", reason: "imu_q left its fault-free range" });
    expect(b.detections).toEqual([{ t: 2.5, label: "imu_q left its fault-free range" }]);
    expect(b.faultMarks).toHaveLength(1);
    expect(modeBands(b.modeChanges.slice(0, 2), 10)).toEqual([{ t0: 3, t1: 10, color: expect.any(String), label: "imu_hold" }]);
  });
  it("keeps a bounded window", () => {
    const b = newBuffers();
    appendFrames(b, Array.from({ length: 50 }, (_, i) => f(i)), 20);
    expect(b.cols.t.length).toBe(20);
    expect(b.cols.t[0]).toBe(30);
    expect(b.cols.north.length).toBe(20);
  });
});
