import { describe, expect, it } from "vitest";
import { apiQuery, cellRunsHref, pageCount, parseRunsList, runsListQuery, toggleSort, updateRunsList } from "./runsList";

describe("runs list state", () => {
  it("round-trips through the URL, defaults left out", () => {
    const s = parseRunsList(new URLSearchParams("campaign_id=7&fault_q=gps.&status=completed&outcome=lost_control&sort=outcome&order=desc&page=3&size=25"));
    expect(s).toMatchObject({ campaign: 7, faultQ: "gps.", status: "completed", outcome: "lost_control", sort: "outcome", order: "desc", page: 3, size: 25 });
    expect(parseRunsList(runsListQuery(s))).toEqual(s);
    expect(runsListQuery(parseRunsList(new URLSearchParams())).toString()).toBe("");
  });

  it("falls back to defaults for what the API would refuse", () => {
    const s = parseRunsList(new URLSearchParams("campaign_id=0&status=flying&sort=colour&order=up&page=-2&size=33&phase=orbit&fault_q=a%00b"));
    expect(s).toEqual({ campaign: null, faultQ: "ab", faultId: "", phase: "", outcome: "", status: "", sort: "id", order: "asc", page: 1, size: 50 });
    expect(parseRunsList(new URLSearchParams("campaign_id=99999999999")).campaign).toBeNull();
    expect(parseRunsList(new URLSearchParams(`fault_q=${"x".repeat(300)}`)).faultQ).toHaveLength(100);
  });

  it("starts at page 1 when a filter changes, keeps the filters when the page does", () => {
    const s = parseRunsList(new URLSearchParams("status=completed&page=4"));
    expect(updateRunsList(s, { outcome: "nominal" }).page).toBe(1);
    expect(updateRunsList(s, { page: 5 })).toMatchObject({ page: 5, status: "completed" });
  });

  it("sorts on a clicked column, flips on the second click", () => {
    const s = parseRunsList(new URLSearchParams("page=2"));
    const a = toggleSort(s, "wall_time_s");
    expect([a.sort, a.order, a.page]).toEqual(["wall_time_s", "asc", 1]);
    const b = toggleSort(a, "wall_time_s");
    expect([b.sort, b.order]).toEqual(["wall_time_s", "desc"]);
    expect(toggleSort(b, "status").order).toBe("asc");
  });

  it("asks the API for the page's offset and size", () => {
    const q = apiQuery(parseRunsList(new URLSearchParams("page=3&size=100&fault_q=imu")));
    expect(q).toMatchObject({ offset: 200, limit: 100, fault_q: "imu", sort: "id", order: "asc", status: undefined });
    expect(pageCount(0, 50)).toBe(1);
    expect(pageCount(101, 50)).toBe(3);
  });
});

describe("runs of a report cell", () => {
  it("links the campaign, fault and phase, and reads back as that filter", () => {
    const href = cellRunsHref(7, "gps.spoofing", "level");
    expect(href).toBe("/runs?campaign_id=7&fault_id=gps.spoofing&phase=level");
    const s = parseRunsList(new URLSearchParams(href.split("?")[1]));
    expect([s.campaign, s.faultId, s.phase, s.page]).toEqual([7, "gps.spoofing", "level", 1]);
  });
  it("leaves the phase out for the matrix's no-phase column", () => {
    expect(cellRunsHref(7, "imu.bias", "-")).toBe("/runs?campaign_id=7&fault_id=imu.bias");
  });
});
