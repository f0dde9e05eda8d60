// What the page's modules share: one object, read by the test hooks too.
export const state = {
  examples: [],
  rendering: null, // { controller }
  lastInfo: null,
  lastDoc: null, // the request of the last successful render
  lastError: null,
  viewer: null, // the Viewer, once WebGL2 came up
  viewerBusy: false,
  viewerError: null,
  viewerKey: null,
  split: { on: false, size: 8, busy: false, key: null },
  mainProbe: null,
  viewerDoc: null, // the request of the probe the viewer shows
  sh: { busy: false, error: null, key: null, forKey: null }, // the diffuse sphere's SH
  roughness: 0,
  upload: { busy: false, done: 0, info: null, error: null }, // the glTF panel
  hdr: { busy: false, done: 0, info: null, error: null }, // the HDR background panel
  renders: 0, // finished render attempts (ok, refused or failed)
};
