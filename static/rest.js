// The console's REST calls to the service (same origin, the session's cookie).

/** A REST call; never throws: a network failure answers {ok: false, status: 0}. */
export async function api(method, path, body) {
  let response;
  try {
    response = await fetch(path, {
      method, headers: body ? { "content-type": "application/json" } : {},
      body: body ? JSON.stringify(body) : undefined, credentials: "same-origin",
    });
  } catch (error) {
    return { ok: false, status: 0, data: { detail: `the service is unreachable (${error.message})` } };
  }
  let data = null;
  try { data = await response.json(); } catch { data = null; }
  return { ok: response.ok, status: response.status, data };
}

/** What went wrong with a REST answer, in words. */
export function failure(answer) {
  return (answer.data && typeof answer.data.detail === "string" && answer.data.detail)
    || `HTTP ${answer.status}`;
}
