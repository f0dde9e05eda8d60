"""Encode: sRGB transfer, face layouts, the PNG writer and the KTX2 and DDS containers."""
