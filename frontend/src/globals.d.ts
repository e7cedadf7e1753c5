// The hooks src/testhooks.js sets on window for the browser tests and benchmarks.
interface Window {
  __lastSent?: { id: string; t: number };
  __lastStarted?: { id: string; t: number; n: number };
  __lastReplay?: { id: string | null; t: number };
  __lastUpdate?: { id: string; t: number; metrics?: Record<string, unknown>; n?: number; error?: unknown };
  __tabId?: string;
  __marks?: { mark: 'offline' | 'stale' | null; text: string };
  __flexarm?: Record<string, unknown>;
  __adaptive?: { estimate?: unknown; marker?: unknown; compare?: unknown };
  __lab?: { exercise: string | null; checks: unknown[]; allPassed?: boolean; submitted?: unknown };
}
