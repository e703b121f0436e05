// react-query hooks over the generated client.
import { useQuery } from "@tanstack/react-query";
import type { CatalogFault } from "../lib/builder";
import { api, unwrap } from "./client";

export function useCatalog() {
  return useQuery({
    queryKey: ["faults"],
    queryFn: async () => unwrap(await api.GET("/api/v1/faults")) as unknown as CatalogFault[],
    staleTime: 600_000,
  });
}

export interface Mission {
  id: string;
  name: string;
  target_north_m: number;
  target_east_m: number;
  strike_radius_m: number;
  cruise_alt_agl_m: number;
  cruise_speed_mps: number;
  max_duration_s: number;
  [k: string]: unknown;
}

export function useMissions() {
  return useQuery({
    queryKey: ["missions"],
    queryFn: async () => unwrap(await api.GET("/api/v1/missions")) as unknown as Mission[],
    staleTime: 600_000,
  });
}

export function useAircraft() {
  return useQuery({
    queryKey: ["aircraft"],
    queryFn: async () => unwrap(await api.GET("/api/v1/aircraft")) as unknown as { id: string; name: string; servo_channels: string[] }[],
    staleTime: 600_000,
  });
}

export function useRun(id: number, refetchMs: number | false = false) {
  return useQuery({
    queryKey: ["run", id],
    enabled: id > 0,
    queryFn: async () => unwrap(await api.GET("/api/v1/runs/{run_id}", { params: { path: { run_id: id } } })),
    refetchInterval: refetchMs,
  });
}

export function useCampaign(id: number, refetchMs: number | false = false) {
  return useQuery({
    queryKey: ["campaign", id],
    enabled: id > 0,
    queryFn: async () => unwrap(await api.GET("/api/v1/campaigns/{campaign_id}", { params: { path: { campaign_id: id } } })),
    refetchInterval: refetchMs,
  });
}
