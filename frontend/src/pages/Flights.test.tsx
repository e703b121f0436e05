// @vitest-environment jsdom
import { act, cleanup, fireEvent, render, screen } from "@testing-library/react";
import { MemoryRouter } from "react-router-dom";
import { afterEach, describe, expect, it, vi } from "vitest";
import { ApiError } from "../api/client";
import type { Flight, FlightDetail, UploadRequest } from "../lib/flights";
import { FlightTable, UploadForm } from "./Flights";

afterEach(cleanup);

function flight(over: Partial<Flight> = {}): Flight {
  return {
    id: 3,
    name: "field-test",
    source_format: "tlog",
    sha256: "ab".repeat(32),
    size_bytes: 2048,
    duration_s: 95.5,
    start_time_utc: null,
    n_samples: 4775,
    rate_hz: 50,
    n_channels: 12,
    n_warnings: 1,
    created_by: "op",
    created_at: "2026-12-16T06:00:00Z",
    ...over,
  };
}

describe("FlightTable", () => {
  it("deletes only after the confirmation", () => {
    const onDelete = vi.fn();
    render(
      <MemoryRouter>
        <FlightTable items={[flight()]} canOperate onDelete={onDelete} />
      </MemoryRouter>,
    );
    expect(screen.getByText("2.00 kB")).toBeTruthy();
    expect(screen.getByText("1 warning")).toBeTruthy();
    fireEvent.click(screen.getByText("Delete"));
    expect(onDelete).not.toHaveBeenCalled();
    fireEvent.click(screen.getByText("Keep"));
    expect(screen.queryByText("Delete field-test?")).toBeNull();
    fireEvent.click(screen.getByText("Delete"));
    fireEvent.click(screen.getByText("Delete field-test?"));
    expect(onDelete).toHaveBeenCalledWith(3);
  });
  it("offers no delete to a viewer", () => {
    render(
      <MemoryRouter>
        <FlightTable items={[flight()]} canOperate={false} onDelete={vi.fn()} />
      </MemoryRouter>,
    );
    expect(screen.queryByText("Delete")).toBeNull();
  });
});

describe("UploadForm", () => {
  function setup() {
    let resolve: (f: FlightDetail) => void = () => {};
    let reject: (e: unknown) => void = () => {};
    let seen: UploadRequest | null = null;
    const upload = vi.fn((req: UploadRequest) => {
      seen = req;
      return { promise: new Promise<FlightDetail>((res, rej) => ((resolve = res), (reject = rej))), abort: vi.fn() };
    });
    const onDone = vi.fn();
    render(<UploadForm onDone={onDone} upload={upload} />);
    const file = new File([new Uint8Array(3 * 1024 * 1024)], "flight.tlog");
    fireEvent.change(screen.getByLabelText("flight log file"), { target: { files: [file] } });
    fireEvent.click(screen.getByText("Upload"));
    return { upload, onDone, resolve: (f: FlightDetail) => resolve(f), reject: (e: unknown) => reject(e), req: () => seen! };
  }

  it("shows the size, the progress and hands the stored flight on", async () => {
    const t = setup();
    expect(screen.getByTestId("upload-size").textContent).toContain("3.00 MB");
    expect(t.upload).toHaveBeenCalledTimes(1);
    act(() => t.req().onProgress?.({ loaded: 1.5 * 1024 * 1024, total: 3 * 1024 * 1024 }));
    const bar = screen.getByTestId("upload-progress");
    expect(bar.getAttribute("aria-valuenow")).toBe("50");
    expect(bar.textContent).toContain("1.50 MB of 3.00 MB");
    expect(screen.queryByTestId("upload-importing")).toBeNull();
    act(() => t.req().onProgress?.({ loaded: 3 * 1024 * 1024, total: 3 * 1024 * 1024 }));
    expect(screen.getByTestId("upload-importing").textContent).toContain("importing");
    await act(async () => t.resolve({ id: 9 } as FlightDetail));
    expect(t.onDone).toHaveBeenCalledWith({ id: 9 });
  });

  it("shows the server's message when the upload is refused", async () => {
    const t = setup();
    await act(async () => t.reject(new ApiError(422, "file: tlog lacks: imu_roll_rad", "file")));
    expect(screen.getByRole("alert").textContent).toContain("file: tlog lacks: imu_roll_rad");
    expect(t.onDone).not.toHaveBeenCalled();
  });
});
