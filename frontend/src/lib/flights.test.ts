import { describe, expect, it } from "vitest";
import { ApiError } from "../api/client";
import { aircraftText, commandPanel, flightPanels, fmtBytes, uploadError, uploadFlight, uploadFraction } from "./flights";

describe("fmtBytes", () => {
  it("uses binary units", () => {
    expect(fmtBytes(0)).toBe("0 B");
    expect(fmtBytes(1023)).toBe("1023 B");
    expect(fmtBytes(1536)).toBe("1.50 kB");
    expect(fmtBytes(256 * 1024 * 1024)).toBe("256.0 MB");
    expect(fmtBytes(-1)).toBe("—");
    expect(fmtBytes(null)).toBe("—");
  });
});

describe("uploadError", () => {
  it("keeps the server's message and field", () => {
    const body = JSON.stringify({ detail: "file: tlog lacks: imu_roll_rad", field: "file", message: "tlog lacks: imu_roll_rad" });
    const e = uploadError(422, body);
    expect(e).toBeInstanceOf(ApiError);
    expect(e.status).toBe(422);
    expect(e.message).toBe("file: tlog lacks: imu_roll_rad");
    expect(e.field).toBe("file");
  });
  it("names the limit of a refused size", () => {
    const body = JSON.stringify({ detail: "body: request body larger than 1,000 bytes (UAVSIM_MAX_FLIGHT_UPLOAD_BYTES)", field: "body" });
    expect(uploadError(413, body).message).toContain("UAVSIM_MAX_FLIGHT_UPLOAD_BYTES");
  });
  it("says so when nothing reached the server, and shows a non-JSON answer", () => {
    expect(uploadError(0, "").message).toMatch(/did not reach the server/);
    expect(uploadError(502, "Bad Gateway").message).toBe("upload failed: HTTP 502 Bad Gateway");
  });
});

describe("uploadFraction", () => {
  it("is 0 before the size is known and clamped to 1", () => {
    expect(uploadFraction(null)).toBe(0);
    expect(uploadFraction({ loaded: 5, total: 0 })).toBe(0);
    expect(uploadFraction({ loaded: 25, total: 100 })).toBe(0.25);
    expect(uploadFraction({ loaded: 120, total: 100 })).toBe(1);
  });
});

describe("flightPanels", () => {
  it("keeps only panels with channels present, each with only those channels", () => {
    const panels = flightPanels(["t_s", "imu_roll_rad", "baro_alt_m", "cmd_throttle_norm"]);
    expect(panels.map((p) => p.title)).toEqual(["AHRS roll / pitch (°)", "altitude (m)", "throttle command (%)"]);
    const att = panels[0];
    expect(att.ch).toEqual(["imu_roll_rad"]);
    expect(att.labels).toEqual(["roll"]);
    expect(att.scale[0]).toBeCloseTo(180 / Math.PI);
    expect(panels[1].ch).toEqual(["baro_alt_m"]);
    expect(flightPanels(["t_s"])).toEqual([]);
  });
  it("draws every surface command in one panel", () => {
    const p = commandPanel(["cmd_left_ruddervator_rad", "cmd_throttle_norm", "cmd_front_left_aileron_rad"]);
    expect(p?.ch).toEqual(["cmd_left_ruddervator_rad", "cmd_front_left_aileron_rad"]);
    expect(p?.labels).toEqual(["left ruddervator", "front left aileron"]);
    expect(commandPanel(["imu_roll_rad"])).toBeNull();
  });
});

/** A stand-in for XMLHttpRequest recording what is sent and letting the test play the server. */
class FakeXhr {
  method = "";
  url = "";
  headers: Record<string, string> = {};
  body: FormData | null = null;
  status = 0;
  responseText = "";
  upload: { onprogress: ((ev: ProgressEvent) => void) | null } = { onprogress: null };
  onload: (() => void) | null = null;
  onerror: (() => void) | null = null;
  onabort: (() => void) | null = null;
  open(method: string, url: string) {
    this.method = method;
    this.url = url;
  }
  setRequestHeader(k: string, v: string) {
    this.headers[k] = v;
  }
  send(body: FormData) {
    this.body = body;
  }
  abort() {
    this.onabort?.();
  }
}

describe("uploadFlight", () => {
  it("posts the file, mapping and name as form data and reports progress", async () => {
    const xhr = new FakeXhr();
    const seen: number[] = [];
    const file = new File([new Uint8Array(100)], "a.csv");
    const mapping = new File(["t_s: time"], "m.yaml");
    const req = uploadFlight({ file, mapping, name: " my flight ", onProgress: (p) => seen.push(p.loaded), xhr: xhr });
    expect(xhr.method).toBe("POST");
    expect(xhr.url).toBe("/api/v1/flights");
    expect((xhr.body?.get("file") as File).name).toBe("a.csv");
    expect((xhr.body?.get("mapping") as File).name).toBe("m.yaml");
    expect(xhr.body?.get("name")).toBe("my flight");
    xhr.upload.onprogress?.({ lengthComputable: true, loaded: 40, total: 100 } as ProgressEvent);
    xhr.upload.onprogress?.({ lengthComputable: false, loaded: 70, total: 0 } as ProgressEvent);
    xhr.upload.onprogress?.({ lengthComputable: true, loaded: 100, total: 100 } as ProgressEvent);
    expect(seen).toEqual([40, 100]);
    xhr.status = 201;
    xhr.responseText = JSON.stringify({ id: 7, name: "my flight" });
    xhr.onload?.();
    await expect(req.promise).resolves.toMatchObject({ id: 7 });
  });
  it("rejects with the server's message", async () => {
    const xhr = new FakeXhr();
    const req = uploadFlight({ file: new File(["x"], "x.png"), xhr: xhr });
    expect(xhr.body?.get("mapping")).toBeNull();
    expect(xhr.body?.get("name")).toBeNull();
    xhr.status = 422;
    xhr.responseText = JSON.stringify({ detail: "file: unknown log format", field: "file" });
    xhr.onload?.();
    await expect(req.promise).rejects.toMatchObject({ status: 422, message: "file: unknown log format" });
  });
  it("rejects when aborted", async () => {
    const xhr = new FakeXhr();
    const req = uploadFlight({ file: new File(["x"], "x.tlog"), xhr: xhr });
    req.abort();
    await expect(req.promise).rejects.toMatchObject({ message: "upload cancelled" });
  });
});

describe("aircraftText", () => {
  it("names the documented model, or the variant and the scales it changes", () => {
    expect(aircraftText({ aircraft: "coyote" })).toBe("coyote (as documented)");
    expect(aircraftText({ aircraft: "coyote", variant: null })).toBe("coyote (as documented)");
    const v = { variant: "perturbed-fit", scales: { lift_slope: 1, pitch_damping: 1.3, elevator_power: 0.8 }, fitted_from: "sha256:0123456789abcdef0123" };
    expect(aircraftText({ aircraft: "coyote", variant: v })).toBe(
      "coyote · variant perturbed-fit (pitch_damping ×1.3, elevator_power ×0.8) · fitted from sha256:0123456789ab…",
    );
    expect(aircraftText({ aircraft: "coyote", variant: { variant: "same", scales: { lift_slope: 1 } } })).toBe("coyote · variant same (all scales 1)");
  });
});

