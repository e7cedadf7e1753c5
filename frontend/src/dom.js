// DOM shorthands.

/**
 * The first element matching ``sel``. Typed as an input (the dashboard mostly reads and writes
 * inputs, selects and buttons by selector), so .value/.checked/.disabled type-check.
 * @param {string} sel
 * @param {ParentNode} [root]
 * @returns {HTMLInputElement}
 */
export const $ = (sel, root = document) => /** @type {HTMLInputElement} */ (root.querySelector(sel));

/**
 * Every element matching ``sel``.
 * @param {string} sel
 * @param {ParentNode} [root]
 * @returns {HTMLElement[]}
 */
export const $$ = (sel, root = document) => /** @type {HTMLElement[]} */ (Array.from(root.querySelectorAll(sel)));
