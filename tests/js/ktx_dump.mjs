// Independent KTX2 reader for the tests: parses a .ktx2 file with ktx-parse (not our
// Python code) and prints what it sees as JSON. ktx-parse leaves zstd levels compressed,
// so they are inflated here with fzstd, a pure-JS decoder, to keep Python out of the loop.
//
// Usage: node tests/js/ktx_dump.mjs FILE.ktx2 (or dump(bytes) from serve.mjs)
import { readFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';
import { read, KHR_SUPERCOMPRESSION_NONE, KHR_SUPERCOMPRESSION_ZSTD } from 'ktx-parse';
import { decompress } from 'fzstd';

export function dump(bytes) {
  const c = read(bytes);

  const inflate = (data) => {
    if (c.supercompressionScheme === KHR_SUPERCOMPRESSION_NONE) return data;
    if (c.supercompressionScheme === KHR_SUPERCOMPRESSION_ZSTD) return decompress(data);
    throw new Error(`unsupported supercompressionScheme ${c.supercompressionScheme}`);
  };

  const text = (v) => {
    // ktx-parse decodes only KTX* keys; other values come back as bytes. Ours are
    // NUL-terminated UTF-8, so drop the terminator the way ktx-parse does for KTX* keys.
    if (typeof v === 'string') return v;
    const s = new TextDecoder().decode(v);
    return s.endsWith('\0') ? s.slice(0, -1) : s;
  };

  return {
    vkFormat: c.vkFormat,
    typeSize: c.typeSize,
    pixelWidth: c.pixelWidth,
    pixelHeight: c.pixelHeight,
    pixelDepth: c.pixelDepth,
    layerCount: c.layerCount,
    faceCount: c.faceCount,
    levelCount: c.levelCount,
    supercompressionScheme: c.supercompressionScheme,
    dfd: c.dataFormatDescriptor.map((d) => ({
      vendorId: d.vendorId,
      descriptorType: d.descriptorType,
      versionNumber: d.versionNumber,
      colorModel: d.colorModel,
      colorPrimaries: d.colorPrimaries,
      transferFunction: d.transferFunction,
      flags: d.flags,
      texelBlockDimension: d.texelBlockDimension,
      bytesPlane: d.bytesPlane,
      samples: d.samples.map((s) => ({
        bitOffset: s.bitOffset,
        bitLength: s.bitLength,
        channelType: s.channelType & 0x0f,
        qualifiers: s.channelType & 0xf0,
        samplePosition: s.samplePosition,
        // ktx-parse reads these as int32 when the SIGNED qualifier is set; report the
        // raw 32-bit pattern so float bounds compare as 0xBF800000 / 0x3F800000.
        lower: s.sampleLower >>> 0,
        upper: s.sampleUpper >>> 0,
      })),
    })),
    // A list, not an object, so the order in the file is visible to the test.
    keyValue: Object.entries(c.keyValue).map(([key, value]) => ({ key, value: text(value) })),
    levels: c.levels.map((level) => {
      const data = inflate(level.levelData);
      return {
        byteLength: level.levelData.byteLength,
        uncompressedByteLength: level.uncompressedByteLength,
        inflatedByteLength: data.byteLength,
        data: Buffer.from(data.buffer, data.byteOffset, data.byteLength).toString('base64'),
      };
    }),
  };
}

if (import.meta.url === pathToFileURL(process.argv[1]).href) {
  const file = process.argv[2];
  if (!file) {
    console.error('usage: node ktx_dump.mjs FILE.ktx2');
    process.exit(2);
  }
  process.stdout.write(JSON.stringify(dump(new Uint8Array(readFileSync(file)))));
}
