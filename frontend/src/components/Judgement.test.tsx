import { cleanup, render, screen, within } from "@testing-library/react";
import { afterEach, describe, expect, it } from "vitest";
import type { CampaignDiagnosis, RunDiagnosis } from "../api/client";
import { confusion, topProbabilities } from "../lib/diagnosis";
import DiagnosisScores from "./DiagnosisScores";
import Judgement from "./Judgement";

afterEach(cleanup);

// A judgement as GET /runs/{id}/diagnosis returns it (trimmed from a real servo.stuck run)
const run: RunDiagnosis = {
  run_id: 7,
  is_baseline: false,
  fault_id: "servo.stuck",
  onset_s: 4.0,
  signature: ["pos_left_ruddervator_rad", "imu_q_radps"],
  error: null,
  diagnosis: {
    detected: true,
    detection_time_s: 5.04,
    component: "servo",
    mode: "servo.stuck",
    channel: "left_ruddervator,right_ruddervator",
    probabilities: { "servo.stuck": 0.86, "servo.loose": 0.11, "servo.damage": 0.02, "gps.spoofing": 0.0 },
    evidence: [
      { feature: "servo_left_ruddervator", value: 0.1123, unit: "rad", reference: 0.000698, ratio: 160.8, text: "servo position against its command" },
    ],
    summary: "servo position against its command (left ruddervator): 6.85 deg, 160.8x its fault-free level: servo.stuck",
    candidates: [
      { component: "servo", mode: "servo.stuck", channel: "left_ruddervator", score: 0.86, evidence_for: ["does not move"], evidence_against: [] },
      { component: "servo", mode: "servo.loose", channel: "left_ruddervator", score: 0.11, evidence_for: [], evidence_against: ["no free play"] },
    ],
    prediction: {
      made_at_s: 5.04,
      impact_time_s: 61.2,
      impact_north_m: 820.4,
      impact_east_m: -35.0,
      miss_distance_m: 410.0,
      target_reachable: false,
      glide_range_m: 2300,
      basis: "glide at the current sink rate",
    },
    layers: { rules: "servo.stuck", classifier: "servo.stuck", agree: true },
    diagnoser: "uavsim-default",
  },
};

describe("Judgement", () => {
  it("shows what failed, when, how sure, why, and what comes next", () => {
    render(<Judgement data={run} />);
    const j = screen.getByTestId("judgement");
    expect(j.dataset.detected).toBe("yes");
    expect(j.dataset.mode).toBe("servo.stuck");
    expect(j.textContent).toContain("left_ruddervator, right_ruddervator");
    expect(j.textContent).toContain("+1.04 s after the onset");
    expect(screen.getByTestId("judgement-sentence").textContent).toContain("160.8x its fault-free level");
    const probs = within(screen.getByTestId("probabilities")).getAllByRole("row").slice(1);
    expect(probs.map((r) => r.textContent)).toEqual(["servo.stuck 86.0 %", "servo.loose 11.0 %", "servo.damage 2.0 %"]);
    const ev = within(screen.getByTestId("evidence")).getAllByRole("row")[1];
    expect(ev.textContent).toContain("0.112 rad"); // the value ...
    expect(ev.textContent).toContain("6.98e-4 rad"); // ... against its fault-free level
    expect(ev.textContent).toContain("160.8×");
    expect(screen.getByTestId("candidates").textContent).toContain("against: no free play");
    expect(screen.getByTestId("prediction").textContent).toContain("out of reach; can still glide about 2.3 km");
  });

  it("says so when nothing was detected, and when the analysis failed", () => {
    const clean = { ...run, diagnosis: { ...run.diagnosis!, detected: false, mode: null, detection_time_s: null, evidence: [], candidates: [], prediction: null } };
    const { unmount } = render(<Judgement data={clean} />);
    expect(screen.getByTestId("judgement").dataset.detected).toBe("no");
    expect(screen.getByTestId("judgement").textContent).toContain("no fault detected");
    expect(screen.queryByTestId("evidence")).toBeNull();
    unmount();
    render(<Judgement data={{ ...run, diagnosis: null, error: "ValueError: too short" }} />);
    expect(screen.getByTestId("judgement").textContent).toContain("could not judge this run: ValueError: too short");
  });
});

const scores: CampaignDiagnosis = {
  campaign_id: 3,
  campaign: "test",
  diagnoser: "uavsim-default",
  not_analysed: 1,
  runs: 6,
  fault_runs: 5,
  with_signature: 4,
  without_signature: 1,
  without_signature_runs: ["12"],
  fault_never_active: 0,
  detected: 4,
  component_accuracy: 1,
  mode_accuracy: 0.75,
  channel_accuracy: 0.75,
  detection_delay_s: { p50: 0.4, p90: 1.2, mean: 0.6 },
  false_alarms: 0,
  early_alarms: 0,
  fault_free_hours: 0.05,
  rules_classifier_agreement: 1,
  impact_error_frac: { p50: null, p90: null, runs: 0 },
  confusion_mode: { "gps.spoofing": { "gps.spoofing": 2 }, "servo.stuck": { "servo.stuck": 1, "servo.loose": 1 } },
  confusion_component: { gps: { gps: 2 }, servo: { servo: 2 } },
  per_mode: {
    "gps.spoofing": { runs: 2, recall: 1, channel_accuracy: 1, detected: 1 },
    "servo.stuck": { runs: 2, recall: 0.5, channel_accuracy: 0.5, detected: 1 },
  },
  errors: [{ id: "9", mode: "servo.stuck", judged_mode: "servo.loose", judged_channel: "left_ruddervator", delay_s: 0.5 }],
};

describe("DiagnosisScores", () => {
  it("draws the mode confusion matrix and the per-mode recall, misses on their own line", () => {
    render(<DiagnosisScores data={scores} />);
    const m = screen.getByTestId("confusion");
    const head = within(m).getAllByRole("columnheader").map((h) => h.textContent);
    expect(head).toEqual(["", "gps.spoofing", "servo.stuck", "servo.loose"]);
    expect(m.querySelector('[data-cell="servo.stuck|servo.loose"]')?.textContent).toBe("1");
    expect(m.querySelector('[data-cell="servo.stuck|servo.loose"]')?.className).toBe("miss");
    expect(m.querySelector('[data-cell="gps.spoofing|gps.spoofing"]')?.className).toBe("hit");
    expect(screen.getByTestId("per-mode").querySelector('[data-mode="servo.stuck"]')?.textContent).toContain("50 %");
    expect(screen.getByTestId("diagnosis-misses").textContent).toContain("misses without a signature: 1 (runs 12)");
    expect(screen.getByTestId("diagnosis-scores").textContent).toContain("mode 75.0 %");
  });
});

describe("diagnosis helpers", () => {
  it("orders judged columns: the true modes, then the others, none last", () => {
    const c = confusion({ b: { none: 1, z: 2 }, a: { a: 3, b: 1 } });
    expect(c.truths).toEqual(["a", "b"]);
    expect(c.judged).toEqual(["a", "b", "z", "none"]);
    expect([c.count("b", "z"), c.count("a", "none"), c.total]).toEqual([2, 0, 7]);
  });
  it("keeps the most probable classes, zeros out", () => {
    expect(topProbabilities({ x: 0.2, y: 0.5, w: 0.2, z: 0 }, 2)).toEqual([["y", 0.5], ["w", 0.2]]);
  });
});
