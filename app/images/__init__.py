"""Uploaded HDR environment images (POST /images): streamed, validated, content-addressed."""
