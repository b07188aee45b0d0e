// The JSON API of limbsim.app.api, as small async functions.
//
// Every error answer of the API has the body {"detail": {field, value, allowed, hint, message}};
// such answers are thrown as ApiError so that the page can show the message next to the field.

/** An error answer of the API (status 4xx/5xx) or a network failure (status 0). */
export class ApiError extends Error {
  constructor(status, detail) {
    super(detail.message);
    this.status = status;
    this.detail = detail;
  }
}

async function request(method, url, body) {
  const init = { method, headers: {} };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(url, init);
  } catch (err) {
    throw new ApiError(0, { field: "", message: `the server did not answer (${err.message})` });
  }
  if (!response.ok) {
    let detail;
    try {
      const data = await response.json();
      detail = typeof data.detail === "object" && data.detail !== null
        ? data.detail
        : { field: "", message: String(data.detail) };
    } catch {
      detail = { field: "", message: `${response.status} ${response.statusText}` };
    }
    throw new ApiError(response.status, detail);
  }
  return response;
}

/** GET a JSON document. */
export async function getJSON(url) {
  return (await request("GET", url)).json();
}

/** POST a JSON body and read a JSON answer. */
export async function postJSON(url, body) {
  return (await request("POST", url, body)).json();
}

/** POST a JSON body and read the answer as a Blob (file downloads). */
export async function postBlob(url, body) {
  return (await request("POST", url, body)).blob();
}

/** Decode one series of /api/simulate: a base64 string of little-endian float64, or a list. */
export function decodeSeries(series) {
  if (Array.isArray(series)) {
    return Float64Array.from(series, (v) => (v === null ? NaN : v));
  }
  const text = atob(series);
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i += 1) bytes[i] = text.charCodeAt(i);
  return new Float64Array(bytes.buffer);
}

/**
 * Run a scenario: POST /api/simulate, then decode every series.
 * Returns the answer with `columns` (name -> Float64Array) and, for chains,
 * `geometry.segment_angles_rad` decoded the same way.
 */
export async function simulate(scenario) {
  const data = await postJSON("/api/simulate?encoding=base64", scenario);
  const columns = {};
  for (const [name, series] of Object.entries(data.columns)) columns[name] = decodeSeries(series);
  data.columns = columns;
  if (data.geometry.segment_angles_rad) {
    data.geometry.segment_angles_rad = data.geometry.segment_angles_rad.map(decodeSeries);
  }
  return data;
}

/** Save a Blob as a file through a temporary link. */
export function saveBlob(blob, filename) {
  const url = URL.createObjectURL(blob);
  const link = document.createElement("a");
  link.href = url;
  link.download = filename;
  document.body.appendChild(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
