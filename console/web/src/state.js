// The page's state, also reachable as window.mvcap for the end-to-end tests.
export const state = {};
window.mvcap = state;
