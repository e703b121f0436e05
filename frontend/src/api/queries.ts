// react-query hooks over the generated client.
import { useQuery } from "@tanstack/react-query";
import { api, unwrap } from "./client";

export function useCatalog() {
  return useQuery({
    queryKey: ["faults"],
    queryFn: async () => unwrap(await api.GET("/api/v1/faults")),
    staleTime: 600_000,
  });
}

export function useMissions() {
  return useQuery({
    queryKey: ["missions"],
    queryFn: async () => unwrap(await api.GET("/api/v1/missions")),
    staleTime: 600_000,
  });
}

export function useAircraft() {
  return useQuery({
    queryKey: ["aircraft"],
    queryFn: async () => unwrap(await api.GET("/api/v1/aircraft")),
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
    // an ended campaign changes no more: stop polling it
    refetchInterval: (q) => (q.state.data?.ended ? false : refetchMs),
  });
}
