// @vitest-environment jsdom
import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import { cleanup, render, screen, waitFor } from "@testing-library/react";
import { afterEach, describe, expect, it, vi } from "vitest";
import { DatasetLinks, ReportLinks, signedHref } from "./Downloads";

// the generated client, answered here: the component's part is which path it asks for and what it links
const post = vi.hoisted(() => vi.fn());
vi.mock("../api/client", () => ({
  api: { POST: post },
  unwrap: (res: { data: unknown }) => res.data,
}));

afterEach(() => {
  cleanup();
  post.mockReset();
});

function withClient(ui: React.ReactNode) {
  const qc = new QueryClient({ defaultOptions: { queries: { retry: false } } });
  return render(<QueryClientProvider client={qc}>{ui}</QueryClientProvider>);
}

describe("download links", () => {
  it("signs a path with its token and keeps the query", () => {
    expect(signedHref("/api/v1/runs/3/report", "a.b+c", { format: "pdf" })).toBe("/api/v1/runs/3/report?format=pdf&dl=a.b%2Bc");
    expect(signedHref("/api/v1/runs/3/report", undefined, { format: "pdf" })).toBeUndefined();
  });

  it("asks for a token for the report's path and links both formats with it", async () => {
    post.mockImplementation(async (_url: string, opts: { body: { path: string } }) => ({
      data: { path: opts.body.path, token: "tok-1", expires_in_s: 600 },
    }));
    withClient(<ReportLinks path="/api/v1/campaigns/7/report" ready />);
    await waitFor(() => expect(screen.getByTestId("report-pdf").getAttribute("href")).toBe("/api/v1/campaigns/7/report?format=pdf&dl=tok-1"));
    expect(screen.getByTestId("report-html").getAttribute("href")).toBe("/api/v1/campaigns/7/report?format=html&dl=tok-1");
    expect(screen.getByTestId("report-html").getAttribute("target")).toBe("_blank");
    expect(screen.getByTestId("report-pdf").hasAttribute("download")).toBe(true);
    expect(post).toHaveBeenCalledTimes(1);
    expect(post.mock.calls[0]).toEqual(["/api/v1/auth/download-token", { body: { path: "/api/v1/campaigns/7/report" } }]);
  });

  it("offers nothing to download before a run completed", () => {
    withClient(
      <>
        <ReportLinks path="/api/v1/campaigns/7/report" ready={false} />
        <DatasetLinks campaignId={7} ready={false} />
      </>,
    );
    expect(screen.queryByTestId("report-pdf")).toBeNull();
    expect(screen.queryByTestId("dataset-parquet")).toBeNull();
    expect(screen.getByText(/once a run has completed/)).toBeTruthy();
    expect(post).not.toHaveBeenCalled();
  });
});
