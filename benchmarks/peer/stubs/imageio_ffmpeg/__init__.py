"""Stand-in for `imageio_ffmpeg` in the mjlab site of the peer benchmark (scripts/device/stage_peer.sh).

mjlab 1.6.0 asks it for the ffmpeg binary at import time (to configure mediapy for videos); the real
package bundles an 80 MB ffmpeg. The benchmark records no video.
"""


def get_ffmpeg_exe() -> str:
    """The name mediapy is given; never run, since no video is written."""
    return "ffmpeg"
