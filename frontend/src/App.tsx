import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import { HashRouter, NavLink, Navigate, Route, Routes, useLocation } from "react-router-dom";
import { AuthProvider, useAuth } from "./auth";
import { Loading } from "./components/ui";
import CampaignBuilder from "./pages/CampaignBuilder";
import CampaignDetail from "./pages/CampaignDetail";
import CampaignReport from "./pages/CampaignReport";
import Campaigns from "./pages/Campaigns";
import Dashboard from "./pages/Dashboard";
import Diagnosers from "./pages/Diagnosers";
import Flights from "./pages/Flights";
import FlightView from "./pages/FlightView";
import LiveRun from "./pages/LiveRun";
import Login from "./pages/Login";
import RunAnalysis from "./pages/RunAnalysis";
import Runs from "./pages/Runs";
import Tokens from "./pages/Tokens";
import Users from "./pages/Users";
import Workers from "./pages/Workers";

const queryClient = new QueryClient({
  defaultOptions: { queries: { retry: 1, refetchOnWindowFocus: false, staleTime: 2000 } },
});

function Shell() {
  const { user, loading, logout, isAdmin } = useAuth();
  const loc = useLocation();
  if (loading) return <Loading what="signing in" />;
  if (!user) return <Login />;
  return (
    <div className="shell">
      <a className="skip" href="#main">
        skip to content
      </a>
      <nav className="topnav" aria-label="main">
        <span className="brand">uavsim · fault bench</span>
        <NavLink to="/" end>
          Dashboard
        </NavLink>
        <NavLink to="/campaigns">Campaigns</NavLink>
        <NavLink to="/runs">Runs</NavLink>
        <NavLink to="/flights">Flights</NavLink>
        <NavLink to="/diagnosers">Diagnosers</NavLink>
        <NavLink to="/workers">Workers</NavLink>
        {isAdmin && <NavLink to="/users">Users</NavLink>}
        <NavLink to="/tokens">API tokens</NavLink>
        <span className="spacer" />
        <span className="who" data-testid="who">
          {user.username} · <em>{user.role}</em>
        </span>
        <button type="button" onClick={logout}>
          Sign out
        </button>
      </nav>
      <main id="main" key={loc.pathname}>
        <Routes>
          <Route path="/" element={<Dashboard />} />
          <Route path="/campaigns" element={<Campaigns />} />
          <Route path="/campaigns/new" element={<CampaignBuilder />} />
          <Route path="/campaigns/:id" element={<CampaignDetail />} />
          <Route path="/campaigns/:id/report" element={<CampaignReport />} />
          <Route path="/runs" element={<Runs />} />
          <Route path="/runs/:id" element={<RunAnalysis />} />
          <Route path="/runs/:id/live" element={<LiveRun />} />
          <Route path="/flights" element={<Flights />} />
          <Route path="/flights/:id" element={<FlightView />} />
          <Route path="/diagnosers" element={<Diagnosers />} />
          <Route path="/workers" element={<Workers />} />
          <Route path="/users" element={<Users />} />
          <Route path="/tokens" element={<Tokens />} />
          <Route path="*" element={<Navigate to="/" replace />} />
        </Routes>
      </main>
    </div>
  );
}

export default function App() {
  return (
    <QueryClientProvider client={queryClient}>
      <AuthProvider>
        <HashRouter>
          <Shell />
        </HashRouter>
      </AuthProvider>
    </QueryClientProvider>
  );
}
