// Keyed table rows: a table body shows a list of items in order, reusing each item's row
// between answers (a link keeps its focus) and rebuilding its cells only when it changed.

import { el } from "./dom.js";

/** Show `items` in `body` as rows `<tr data-key-id="…">` in their order: `idOf(item)` names
 * an item's row, `fill(row, item)` fills a row whose `changeKey(item)` differs from its last;
 * `empty()` is the row shown for no items. */
export function showRows(body, items, { idOf, changeKey, fill, empty }) {
  const rows = new Map();
  for (const row of body.querySelectorAll("tr[data-row-id]")) rows.set(row.dataset.rowId, row);
  for (const row of body.querySelectorAll("tr:not([data-row-id])")) row.remove();
  const keep = new Set();
  let previous = null;
  for (const item of items) {
    const id = idOf(item);
    keep.add(id);
    const row = rows.get(id) || el("tr", { "data-row-id": id });
    const key = JSON.stringify(changeKey(item));
    if (row.dataset.key !== key) {
      row.dataset.key = key;
      fill(row, item);
    }
    const next = previous ? previous.nextSibling : body.firstChild;
    if (row !== next) body.insertBefore(row, next);
    previous = row;
  }
  for (const [id, row] of rows) if (!keep.has(id)) row.remove();
  if (items.length === 0) body.append(empty());
}

/** "3 jobs", "newest 50 of 120 studies": what a page of a list shows. */
export function countText(page, one, many = `${one}s`) {
  const shown = page.data.length;
  return page.count > shown ? `newest ${shown} of ${page.count}` : `${page.count} ${page.count === 1 ? one : many}`;
}
