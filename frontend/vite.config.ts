/// <reference types="vitest/config" />
import { defineConfig } from "vite";
import react from "@vitejs/plugin-react";

// The backend serves frontend/dist at /; in development `npm run dev` proxies the API to UAVSIM_API (default :8000).
const api = process.env.UAVSIM_API ?? "http://127.0.0.1:8000";

export default defineConfig({
  plugins: [react()],
  base: "./",
  build: { outDir: "dist", emptyOutDir: true, chunkSizeWarningLimit: 1500 },
  server: { proxy: { "/api": { target: api, ws: true }, "/openapi.json": api } },
  test: { environment: "jsdom", include: ["src/**/*.test.{ts,tsx}"] },
});
