// Following a resource with the service's ETag long-poll (service/api/polling.py): a GET with
// If-None-Match and ?wait=, held by the service until the resource changes (200) or the wait
// is over (304), and issued again at once; after an error, again after a growing pause; none
// while the page is hidden.

import { api } from "./api.js";

/** How long the service may hold one request, seconds (it allows up to 60). */
export const WAIT_SECONDS = 25;
/** The pause after a first failed request, doubled after each further one up to the most. */
const RETRY_FIRST_MS = 1000;
const RETRY_MOST_MS = 30000;
/** The least time between two requests (should an answer come back at once every time). */
const LEAST_INTERVAL_MS = 250;

/** Resolves after `ms` milliseconds, or at once when `signal` aborts. */
export function sleep(ms, signal) {
  return new Promise((resolve) => {
    if (ms <= 0 || signal.aborted) return resolve();
    const done = () => {
      clearTimeout(timer);
      signal.removeEventListener("abort", done);
      resolve();
    };
    const timer = setTimeout(done, ms);
    signal.addEventListener("abort", done);
  });
}

/** Resolves once the page is visible (a hidden tab asks nothing), or when `signal` aborts. */
function visible(signal) {
  return new Promise((resolve) => {
    if (document.visibilityState === "visible" || signal.aborted) return resolve();
    const done = () => {
      if (document.visibilityState !== "visible" && !signal.aborted) return;
      document.removeEventListener("visibilitychange", done);
      resolve();
    };
    document.addEventListener("visibilitychange", done);
    signal.addEventListener("abort", done, { once: true });
  });
}

const withWait = (path) => `${path}${path.includes("?") ? "&" : "?"}wait=${WAIT_SECONDS}`;

/** A signal that aborts with `signal` or when the page is hidden (a held request gives its
 * connection back: a browser opens only a few per host), and its `release()`. */
function untilHidden(signal) {
  const request = new AbortController();
  const abort = () => request.abort();
  const hidden = () => document.visibilityState !== "visible" && abort();
  signal.addEventListener("abort", abort);
  document.addEventListener("visibilitychange", hidden);
  const release = () => {
    signal.removeEventListener("abort", abort);
    document.removeEventListener("visibilitychange", hidden);
  };
  return { signal: request.signal, release };
}

/** Follow the JSON resource at `path` until `signal` aborts: `onChange(data)` with its first
 * version and every changed one; `onError(error)` for each failed request (return false to stop
 * following, e.g. for a 404). After an error the next request is a plain GET (its answer is a
 * 200: the page shows the current version again). */
export async function follow(path, { signal, onChange, onError }) {
  let etag = null;
  let pause = RETRY_FIRST_MS;
  while (!signal.aborted) {
    await visible(signal);
    const started = Date.now();
    const request = untilHidden(signal);
    try {
      const conditional = etag ? { headers: { "If-None-Match": etag }, cache: "no-store" } : {};
      const response = await api(etag ? withWait(path) : path, { ...conditional, signal: request.signal });
      pause = RETRY_FIRST_MS;
      if (response.status !== 304) {
        const data = await response.json();
        if (signal.aborted) return;
        etag = response.headers.get("ETag");
        onChange(data);
      }
    } catch (error) {
      if (signal.aborted) return;
      if (request.signal.aborted) continue; // hidden: asked again once shown
      etag = null;
      if (onError(error) === false) return;
      await sleep(pause, signal);
      pause = Math.min(2 * pause, RETRY_MOST_MS);
    } finally {
      request.release();
    }
    await sleep(LEAST_INTERVAL_MS - (Date.now() - started), signal);
  }
}

/** A loader of the newest of growing versions (e.g. a job's generations), one request at a
 * time: `want(version)` asks for `version`; `load(version)` runs for the newest one asked that
 * is not loaded yet, again every `retryMs` after a failure (`onError(error)`), until `signal`
 * aborts. Returns `want`. */
export function newest(load, { signal, onError = () => {}, retryMs = 3000 }) {
  let loaded = -Infinity;
  let wanted = -Infinity;
  let busy = false;
  async function pump() {
    if (busy || signal.aborted || wanted <= loaded) return;
    busy = true;
    const version = wanted;
    let failed = false;
    try {
      await load(version);
      loaded = Math.max(loaded, version);
    } catch (error) {
      failed = !signal.aborted;
      if (failed) onError(error);
    }
    busy = false;
    if (failed) sleep(retryMs, signal).then(pump);
    else pump();
  }
  return (version) => {
    wanted = Math.max(wanted, version);
    pump();
  };
}
