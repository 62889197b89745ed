"""An IP camera's commonest stream on loopback: MJPEG over HTTP (multipart/x-mixed-replace),
320×240 at 30 fps, encoded with PyAV; it can go away for a while (refusing and dropping
its viewers) and come back, as an unplugged or rebooting camera does."""

from __future__ import annotations

import fractions
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import av
import numpy as np

WIDTH, HEIGHT, FPS = 320, 240, 30


class MjpegCamera:
    """Serves ``http://127.0.0.1:{port}/video.mjpg`` until :meth:`close`."""

    def __init__(self) -> None:
        self._away_until = 0.0
        self._frames = self._jpegs()
        camera = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # http.server's name
                if camera.away:
                    self.send_error(503, "camera rebooting")
                    return
                self.send_response(200)
                self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                self.end_headers()
                number = 0
                try:
                    while not camera.away:
                        data = camera._frames[number % len(camera._frames)]
                        self.wfile.write(
                            b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % len(data)
                            + data
                            + b"\r\n"
                        )
                        number += 1
                        time.sleep(1.0 / FPS)
                except (BrokenPipeError, ConnectionResetError):
                    return

            def log_message(self, *args: object) -> None:
                pass

        self._server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._server.daemon_threads = True
        threading.Thread(target=self._server.serve_forever, daemon=True).start()
        self.url = f"http://127.0.0.1:{self._server.server_address[1]}/video.mjpg"

    @property
    def away(self) -> bool:
        """Whether the camera is gone just now."""
        return time.monotonic() < self._away_until

    def go_away(self, seconds: float) -> None:
        """Drop every viewer and refuse new ones for ``seconds``."""
        self._away_until = time.monotonic() + seconds

    def close(self) -> None:
        """Stop serving."""
        self._server.shutdown()
        self._server.server_close()

    @staticmethod
    def _jpegs() -> list[bytes]:
        codec = av.CodecContext.create("mjpeg", "w")
        codec.width, codec.height, codec.pix_fmt = WIDTH, HEIGHT, "yuvj420p"
        codec.time_base = fractions.Fraction(1, FPS)
        codec.open()
        frames = []
        for index in range(FPS):  # one second of a bar sweeping across, looped
            picture = np.full((HEIGHT, WIDTH, 3), 40, np.uint8)
            left = index * WIDTH // FPS
            picture[:, left : left + WIDTH // FPS] = (240, 200, 40)
            frame = av.VideoFrame.from_ndarray(picture, format="rgb24").reformat(format="yuvj420p")
            frames.append(b"".join(bytes(packet) for packet in codec.encode(frame)))
        return frames
