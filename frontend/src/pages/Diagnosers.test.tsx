// @vitest-environment jsdom
import { cleanup, fireEvent, render, screen, within } from "@testing-library/react";
import { MemoryRouter } from "react-router-dom";
import { afterEach, describe, expect, it, vi } from "vitest";
import type { Schemas } from "../api/client";
import { DiagnoserTable, type Diagnoser, TrainForm } from "./Diagnosers";

afterEach(cleanup);

function diagnoser(over: Partial<Diagnoser>): Diagnoser {
  return {
    id: 1,
    name: "d",
    builtin: false,
    status: "ready",
    progress: 1,
    stage: "",
    error: null,
    sha256: "ab",
    size_bytes: 10,
    version: "uavsim-diagnoser/1",
    features: ["f"],
    campaign_ids: [7],
    training: {},
    evaluations: {},
    evaluation: null,
    is_default: false,
    created_by_id: null,
    created_at: "2026-12-16T06:00:00Z",
    finished_at: null,
    ...over,
  };
}

const campaign = { id: 7, name: "train-set", finished_at: "2026-12-16T05:00:00Z", progress: { completed: 3 } } as Schemas["CampaignOut"];

function table(items: Diagnoser[], canOperate = true) {
  const calls = { evaluate: vi.fn(), default: vi.fn(), download: vi.fn(), delete: vi.fn() };
  render(
    <MemoryRouter>
      <DiagnoserTable
        items={items}
        campaigns={[campaign]}
        canOperate={canOperate}
        onEvaluate={calls.evaluate}
        onDefault={calls.default}
        onDownload={calls.download}
        onDelete={calls.delete}
      />
    </MemoryRouter>,
  );
  return calls;
}

describe("DiagnoserTable", () => {
  it("shows the built-in default, a training's progress and an evaluation's figures", () => {
    table([
      diagnoser({ id: 0, name: "uavsim-default", builtin: true, is_default: true, campaign_ids: [] }),
      diagnoser({ id: 2, name: "learning", status: "training", progress: 0.42, stage: "features of r0" }),
      diagnoser({
        id: 3,
        name: "scored",
        evaluations: { "7": { mode_accuracy: 0.964, component_accuracy: 1, channel_accuracy: 0.5, false_alarms: 0, fault_free_hours: 0.05, detection_delay_s: { p50: 0.28 } } },
      }),
    ]);
    const builtin = screen.getByTestId("diagnoser-0");
    expect(within(builtin).getByTestId("default")).toBeTruthy();
    expect(within(builtin).queryByText("Delete")).toBeNull(); // the built-in cannot be deleted
    expect(within(builtin).queryByText("Make default")).toBeNull(); // it already is
    const bar = within(screen.getByTestId("diagnoser-2")).getByRole("progressbar");
    expect(bar.getAttribute("aria-valuenow")).toBe("42");
    expect(within(screen.getByTestId("diagnoser-2")).getByText("features of r0")).toBeTruthy();
    expect(within(screen.getByTestId("diagnoser-2")).queryByText("Download")).toBeNull(); // no file yet
    const figures = screen.getByTestId("evaluations-3");
    expect(within(figures).getByText("96.4 %")).toBeTruthy();
    expect(within(figures).getByText("0.28 s")).toBeTruthy();
  });

  it("asks for an evaluation on the chosen campaign and makes a diagnoser the default", () => {
    const calls = table([diagnoser({ id: 3, name: "scored" })]);
    const row = screen.getByTestId("diagnoser-3");
    const evaluate = within(row).getByText("Evaluate") as HTMLButtonElement;
    expect(evaluate.disabled).toBe(true); // no campaign chosen yet
    fireEvent.change(within(row).getByLabelText("campaign to evaluate scored on"), { target: { value: "7" } });
    fireEvent.click(evaluate);
    expect(calls.evaluate).toHaveBeenCalledWith(3, 7);
    fireEvent.click(within(row).getByText("Make default"));
    expect(calls.default).toHaveBeenCalledWith(3);
    fireEvent.click(within(row).getByText("Download"));
    expect(calls.download).toHaveBeenCalledTimes(1);
  });

  it("offers a viewer downloads only", () => {
    table([diagnoser({ id: 3 })], false);
    const row = screen.getByTestId("diagnoser-3");
    expect(within(row).getByText("Download")).toBeTruthy();
    expect(within(row).queryByText("Make default")).toBeNull();
    expect(within(row).queryByText("Evaluate")).toBeNull();
    expect(within(row).queryByText("Delete")).toBeNull();
  });
});

describe("TrainForm", () => {
  it("trains once named and given campaigns", () => {
    const onTrain = vi.fn();
    render(<TrainForm campaigns={[campaign]} onTrain={onTrain} busy={false} />);
    const submit = screen.getByText("Train") as HTMLButtonElement;
    expect(submit.disabled).toBe(true);
    fireEvent.change(screen.getByPlaceholderText("e.g. bench-2 winter"), { target: { value: "  winter  " } });
    expect(submit.disabled).toBe(true); // a name but no campaign
    fireEvent.click(screen.getByRole("checkbox"));
    expect(submit.disabled).toBe(false);
    fireEvent.click(submit);
    expect(onTrain).toHaveBeenCalledWith("winter", [7]);
  });
});
