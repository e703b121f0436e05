// @vitest-environment jsdom
import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import { cleanup, fireEvent, render, screen } from "@testing-library/react";
import { MemoryRouter } from "react-router-dom";
import { afterEach, describe, expect, it, vi } from "vitest";
import CampaignBuilder from "./CampaignBuilder";

// the catalog and missions answered here; the page's part is when it shows its own checks
vi.mock("../api/queries", () => ({
  useCatalog: () => ({ data: [], isLoading: false, error: null }),
  useMissions: () => ({ data: [{ id: "short", name: "short", phases: [] }], isLoading: false, error: null }),
  useAircraft: () => ({ data: [], isLoading: false, error: null }),
  useCampaign: () => ({ data: undefined, isLoading: false, error: null }),
}));
vi.mock("../api/client", () => ({ api: { POST: vi.fn() }, errorMessage: String, unwrap: (r: { data: unknown }) => r.data }));
vi.mock("../auth", () => ({ useAuth: () => ({ canOperate: true }) }));

afterEach(cleanup);

function page() {
  return render(
    <QueryClientProvider client={new QueryClient()}>
      <MemoryRouter>
        <CampaignBuilder />
      </MemoryRouter>
    </QueryClientProvider>,
  );
}

describe("CampaignBuilder", () => {
  it("shows no error before the operator types, then each field's own", () => {
    const { container } = page();
    expect(container.querySelectorAll(".ferror")).toHaveLength(0);
    expect(screen.getByTestId("builder-pristine")).toBeTruthy();
    expect((screen.getByText(/Save and start/) as HTMLButtonElement).disabled).toBe(true);

    const name = container.querySelector("input[name=name]") as HTMLInputElement;
    fireEvent.change(name, { target: { value: "x" } });
    expect(screen.queryByTestId("builder-pristine")).toBeNull();
    expect(screen.queryByText("a campaign needs a name")).toBeNull();
    fireEvent.change(name, { target: { value: " " } });
    expect(screen.getByText("a campaign needs a name")).toBeTruthy();
    expect(screen.getByText(/problem\(s\) to fix before saving/)).toBeTruthy();
  });
});
