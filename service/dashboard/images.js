// The pages' figures: fetched with the token → blob → object URL (an <img src> cannot carry
// the token). Each <img id="NAME-img"> has its placeholder <p id="NAME-placeholder">.

import { api, isStatus } from "./api.js";
import { $ } from "./dom.js";

const objectUrls = {}; // image id -> object URL shown

const placeholderOf = (imgId) => $(imgId.replace(/-img$/, "-placeholder"));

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

/** Show the image at `path` (an API path) in <img id="imgId">; throws when it could not be
 * loaded (its placeholder says why: `notFound` for a 404, when given), unless `signal`
 * aborted. */
export async function loadImage(path, imgId, signal, { notFound } = {}) {
  const placeholder = placeholderOf(imgId);
  let blob;
  try {
    blob = await (await api(path, { signal })).blob();
  } catch (error) {
    if (!signal.aborted && !objectUrls[imgId]) {
      if (!isStatus(error, 404)) placeholder.textContent = `The image could not be loaded: ${error.message}`;
      else if (notFound) placeholder.textContent = notFound;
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
