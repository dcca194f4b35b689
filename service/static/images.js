// A job page's figures: fetched with the token → blob → object URL (an <img src> cannot carry
// the token).

import { api, isStatus, jobPath } from "./api.js";
import { $ } from "./dom.js";

const PLACEHOLDERS = { "fitness-img": "fitness-placeholder", "map-img": "map-placeholder" };
const objectUrls = {}; // image id -> object URL shown

/** Empty every figure (on a route change). */
export function releaseImages() {
  for (const [id, url] of Object.entries(objectUrls)) {
    URL.revokeObjectURL(url);
    delete objectUrls[id];
    const img = $(id);
    img.removeAttribute("src");
    img.hidden = true;
  }
}

/** Show figure `plot` (PNG) of job `jobId` after `generation` in <img id="imgId">; throws when
 * it could not be loaded (its placeholder says why), unless `signal` aborted. */
export async function loadImage(jobId, imgId, plot, generation, signal) {
  const placeholder = $(PLACEHOLDERS[imgId]);
  let blob;
  try {
    blob = await (await api(`${jobPath(jobId)}/plots/${plot}.png?g=${generation}`, { signal })).blob();
  } catch (error) {
    if (!signal.aborted && !objectUrls[imgId]) {
      if (!isStatus(error, 404)) placeholder.textContent = `The image could not be loaded: ${error.message}`;
      else if (imgId === "map-img") placeholder.textContent = "The stability map is being computed…";
    }
    throw error;
  }
  if (signal.aborted) return;
  const objectUrl = URL.createObjectURL(blob);
  const img = $(imgId);
  await new Promise((resolve) => {
    img.onload = img.onerror = resolve;
    img.src = objectUrl;
  });
  if (signal.aborted) {
    URL.revokeObjectURL(objectUrl);
    return;
  }
  if (objectUrls[imgId]) URL.revokeObjectURL(objectUrls[imgId]);
  objectUrls[imgId] = objectUrl;
  img.hidden = false;
  placeholder.hidden = true;
}
