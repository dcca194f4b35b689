// The service's /v1 API: fetch() with the bearer token (kept in this browser's localStorage);
// an answer that is neither 2xx nor 304 throws an ApiError.

const TOKEN_KEY = "slipevo.apiToken";

export class ApiError extends Error {
  constructor(status, detail, message) {
    super(message);
    this.status = status; // 0: no answer
    this.detail = detail; // the answer's "detail" (a string, or a 422's list of errors)
  }
}

/** Whether `error` is an ApiError of HTTP status `status`. */
export const isStatus = (error, status) => error instanceof ApiError && error.status === status;

export function storedToken() {
  try {
    return localStorage.getItem(TOKEN_KEY) || "";
  } catch {
    return "";
  }
}

export function saveToken(value) {
  try {
    localStorage.setItem(TOKEN_KEY, value);
  } catch {
    /* private mode: the token lasts for this page only */
  }
}

export function forgetToken() {
  try {
    localStorage.removeItem(TOKEN_KEY);
  } catch {
    /* nothing stored */
  }
}

const unauthorizedListeners = [];

/** Call `listener` whenever the service refuses the token (401). */
export function onUnauthorized(listener) {
  unauthorizedListeners.push(listener);
}

export function detailText(status, detail) {
  if (typeof detail === "string") return detail;
  if (Array.isArray(detail)) return detail.map((d) => d.msg).join("; ");
  return `the service answered ${status}`;
}

/** fetch() with the token: resolves to the Response of a 2xx or 304 answer, throws ApiError
 * otherwise (and AbortError when `signal` aborts). GETs revalidate the browser's copy (the
 * service answers 304 to its ETag) unless `cache` says otherwise. */
export async function api(path, { method = "GET", body, headers: extra, signal, cache } = {}) {
  const headers = new Headers(extra || {});
  const token = storedToken();
  if (token) headers.set("Authorization", `Bearer ${token}`);
  const init = { method, headers, signal, cache: cache || (method === "GET" ? "no-cache" : "no-store") };
  if (body !== undefined) {
    headers.set("Content-Type", "application/json");
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (error) {
    if (signal && signal.aborted) throw error;
    throw new ApiError(0, null, "the service does not answer");
  }
  if (response.status === 401) for (const listener of unauthorizedListeners) listener();
  if (response.ok || response.status === 304) return response;
  let detail = null;
  try {
    detail = (await response.json()).detail;
  } catch {
    /* not JSON */
  }
  throw new ApiError(response.status, detail, detailText(response.status, detail));
}

export const jobPath = (id) => `/v1/jobs/${encodeURIComponent(id)}`;
export const STUDIES_PATH = "/v1/studies";
export const studyPath = (id) => `${STUDIES_PATH}/${encodeURIComponent(id)}`;
