import { createContext, type ReactNode, useCallback, useContext, useEffect, useState } from "react";
import {
  ApiError,
  adoptStoredToken,
  api,
  getToken,
  setToken,
  setUnauthorizedHandler,
  TOKEN_KEY,
  unwrap,
  type User,
} from "./api/client";

interface AuthState {
  user: User | null;
  loading: boolean;
  login: (username: string, password: string) => Promise<void>;
  logout: () => void;
  canOperate: boolean;
  isAdmin: boolean;
}

const Ctx = createContext<AuthState | null>(null);

export function AuthProvider({ children }: { children: ReactNode }) {
  const [user, setUser] = useState<User | null>(null);
  const [loading, setLoading] = useState<boolean>(!!getToken());

  const logout = useCallback(() => {
    setToken(null);
    setUser(null);
  }, []);

  useEffect(() => {
    setUnauthorizedHandler(logout);
    if (getToken()) {
      api
        .GET("/api/v1/auth/me")
        .then((r) => setUser(unwrap(r)))
        .catch(() => logout())
        .finally(() => setLoading(false));
    }
    // another tab signed in (perhaps as someone else) or out: follow it
    const onStorage = (e: StorageEvent) => {
      if (e.key !== TOKEN_KEY) return;
      if (!adoptStoredToken()) {
        setUser(null);
        return;
      }
      api
        .GET("/api/v1/auth/me")
        .then((r) => setUser(unwrap(r)))
        .catch(() => setUser(null));
    };
    window.addEventListener("storage", onStorage);
    return () => {
      setUnauthorizedHandler(null);
      window.removeEventListener("storage", onStorage);
    };
  }, [logout]);

  const login = useCallback(async (username: string, password: string) => {
    const res = await api.POST("/api/v1/auth/token", {
      body: { username, password, grant_type: "password", scope: "" },
      bodySerializer: (b) => new URLSearchParams(b as Record<string, string>),
      headers: { "Content-Type": "application/x-www-form-urlencoded" },
    });
    if (res.response.status === 401 || res.response.status === 400) throw new ApiError(401, "wrong user name or password");
    const tok = unwrap(res);
    setToken(tok.access_token);
    setUser(unwrap(await api.GET("/api/v1/auth/me")));
  }, []);

  const role = user?.role ?? "viewer";
  return (
    <Ctx.Provider value={{ user, loading, login, logout, canOperate: role === "admin" || role === "operator", isAdmin: role === "admin" }}>
      {children}
    </Ctx.Provider>
  );
}

export function useAuth(): AuthState {
  const c = useContext(Ctx);
  if (!c) throw new Error("useAuth outside AuthProvider");
  return c;
}
