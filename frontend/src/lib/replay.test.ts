import { describe, expect, it } from "vitest";
import { ReplayClock, advance, initClock, pause, play, sampleIndex, seek, setSpeed, toggle, valuesAt } from "./replay";

describe("replay clock", () => {
  it("moves only while playing, by wall time times speed", () => {
    let s = initClock(0, 60);
    expect(advance(s, 1).t).toBe(0);
    s = play(s);
    s = advance(s, 1.5);
    expect(s.t).toBeCloseTo(1.5);
    s = setSpeed(s, 10);
    s = advance(s, 0.5);
    expect(s.t).toBeCloseTo(6.5);
    s = pause(s);
    expect(advance(s, 3).t).toBeCloseTo(6.5);
    expect(toggle(s).playing).toBe(true);
  });

  it("refuses speeds outside the list", () => {
    const s = setSpeed(initClock(0, 10), 2);
    expect(s.speed).toBe(2);
    expect(setSpeed(s, 3).speed).toBe(2);
    expect(setSpeed(s, 0.5).speed).toBe(0.5);
  });

  it("clamps a seek to the run's span", () => {
    const s = initClock(0, 60);
    expect(seek(s, 12.5).t).toBe(12.5);
    expect(seek(s, -3).t).toBe(0);
    expect(seek(s, 99).t).toBe(60);
    expect(seek(s, Number.NaN).t).toBe(0);
    expect(initClock(0, 60, 500).t).toBe(60);
  });

  it("stops at the end and plays from the start again", () => {
    let s = play(initClock(0, 10));
    s = setSpeed(s, 5);
    s = advance(s, 3);
    expect(s.t).toBe(10);
    expect(s.playing).toBe(false);
    s = play(s);
    expect(s.t).toBe(0);
    expect(s.playing).toBe(true);
  });

  it("the store advances by the time between frames and tells its listeners", () => {
    const c = new ReplayClock(0, 100);
    const seen: number[] = [];
    c.subscribe((s) => seen.push(s.t));
    c.tick(0); // paused: nothing
    c.apply(play);
    c.tick(1000); // first frame only sets the reference
    c.tick(1100);
    c.tick(1200);
    expect(c.getState().t).toBeCloseTo(0.2);
    c.apply((s) => setSpeed(s, 10));
    c.tick(5000); // the reference restarted with the speed change: no jump
    c.tick(5100);
    expect(c.getState().t).toBeCloseTo(1.2);
    c.tick(60_000); // a background tab: at most a quarter second of wall time
    expect(c.getState().t).toBeCloseTo(3.7);
    c.apply((s) => seek(s, 50));
    expect(seen.at(-1)).toBe(50);
    c.setSpan(0, 20);
    expect(c.getState().t).toBe(20);
  });
});

describe("sampleIndex", () => {
  const ts = [0, 0.02, 0.04, 0.06];
  it("holds the last sample at or before t", () => {
    expect(sampleIndex(ts, 0.03)).toBe(1);
    expect(sampleIndex(ts, 0.04)).toBe(2);
    expect(sampleIndex(ts, -1)).toBe(0);
    expect(sampleIndex(ts, 9)).toBe(3);
    expect(sampleIndex([], 1)).toBe(-1);
  });
});

describe("valuesAt", () => {
  it("shows each channel's stored sample at the replay time, on its own stamps", () => {
    const series = {
      roll_rad: { t_s: [0, 0.02, 0.04], values: [0.1, 0.2, 0.3] },
      mode: { t_s: [0, 0.04], values: [0, 2] },
      gps_satellites: undefined,
    };
    expect(valuesAt(series, 0.03, "roll_rad")).toEqual({ t_s: 0.02, values: { roll_rad: 0.2, mode: 0, gps_satellites: null } });
    expect(valuesAt(series, 1, "roll_rad")).toEqual({ t_s: 0.04, values: { roll_rad: 0.3, mode: 2, gps_satellites: null } });
  });
});
