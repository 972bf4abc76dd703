#!/usr/bin/env bash
# Installs what lanesprite's tests and video input need that cargo does not
# bring: ffmpeg (for .avi/.mp4 input and ffprobe checks). Idempotent: does
# nothing when ffmpeg is already on PATH. Debian/Ubuntu (apt-get) only.
set -euo pipefail

if command -v ffmpeg >/dev/null 2>&1; then
    echo "setup: ffmpeg already installed ($(command -v ffmpeg))"
    exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "setup: ffmpeg is missing and apt-get is not available; install ffmpeg by hand" >&2
    exit 1
fi

# Use sudo only when we are not root already.
SUDO=()
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo)
    else
        echo "setup: not root and sudo is not available; cannot install ffmpeg" >&2
        exit 1
    fi
fi

echo "setup: installing ffmpeg from Debian packages"
"${SUDO[@]}" apt-get update
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ffmpeg
command -v ffmpeg >/dev/null 2>&1 || { echo "setup: ffmpeg still not on PATH after install" >&2; exit 1; }
echo "setup: ffmpeg installed ($(command -v ffmpeg))"
