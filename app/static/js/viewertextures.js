// Each probe is uploaded twice, rows exactly as stored (UNPACK_FLIP_Y stays false): as a
// TEXTURE_CUBE_MAP (filtered seamlessly by WebGL2) and as a TEXTURE_2D_ARRAY of six layers
// that the shader samples face by face to emulate hardware without seamless filtering.

// probe: { size, pixel, levels: [{ size, faces: [6 x typed array] }] } -> { cube, arr, levels }
export function uploadProbe(gl, probe, nearest) {
  const levels = probe.levels.length;
  const n = probe.size;
  const half = probe.pixel === 'rgba16f';
  const internal = half ? gl.RGBA16F : gl.SRGB8_ALPHA8;
  const type = half ? gl.HALF_FLOAT : gl.UNSIGNED_BYTE;
  gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  const cube = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_CUBE_MAP, cube);
  gl.texStorage2D(gl.TEXTURE_CUBE_MAP, levels, internal, n, n);
  const arr = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D_ARRAY, arr);
  gl.texStorage3D(gl.TEXTURE_2D_ARRAY, levels, internal, n, n, 6);
  probe.levels.forEach((level, l) => {
    const s = level.size;
    level.faces.forEach((face, f) => {
      gl.bindTexture(gl.TEXTURE_CUBE_MAP, cube);
      gl.texSubImage2D(gl.TEXTURE_CUBE_MAP_POSITIVE_X + f, l, 0, 0, s, s, gl.RGBA, type, face);
      gl.bindTexture(gl.TEXTURE_2D_ARRAY, arr);
      gl.texSubImage3D(gl.TEXTURE_2D_ARRAY, l, 0, 0, f, s, s, 1, gl.RGBA, type, face);
    });
  });
  const textures = { cube, arr, levels };
  setFilter(gl, textures, nearest);
  return textures;
}

// The shader asks for whole levels (textureLod at integers) and blends them itself; each
// face is clamped at its edges.
export function setFilter(gl, t, nearest) {
  const mag = nearest ? gl.NEAREST : gl.LINEAR;
  const min = t.levels > 1 ? (nearest ? gl.NEAREST_MIPMAP_NEAREST : gl.LINEAR_MIPMAP_NEAREST) : mag;
  for (const [target, tex] of [
    [gl.TEXTURE_CUBE_MAP, t.cube],
    [gl.TEXTURE_2D_ARRAY, t.arr],
  ]) {
    gl.bindTexture(target, tex);
    gl.texParameteri(target, gl.TEXTURE_MAG_FILTER, mag);
    gl.texParameteri(target, gl.TEXTURE_MIN_FILTER, min);
    gl.texParameteri(target, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(target, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    gl.texParameteri(target, gl.TEXTURE_WRAP_R, gl.CLAMP_TO_EDGE);
  }
}

export function releaseProbe(gl, t) {
  gl.deleteTexture(t.cube);
  gl.deleteTexture(t.arr);
}
