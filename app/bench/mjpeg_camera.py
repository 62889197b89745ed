"""An IP camera's commonest stream on loopback: MJPEG over HTTP (``multipart/x-mixed-replace``)
at 30 fps, encoded with PyAV, for the benches and the tests. Each frame shows its number in
16 black or white bars (:mod:`app.bench.video_measure` reads them back), and the wall time
each number was sent is kept, so that a console's display of it gives the latency from the
camera's wire to the glass. The camera can go away for a while (refusing and dropping its
viewers) and come back, as an unplugged or rebooting camera does."""

from __future__ import annotations

import fractions
import threading
import time
from collections import OrderedDict
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import av
import numpy as np

BARS = 16  # bits of the frame number shown
SENT_KEPT = 4096  # frame numbers whose sending time is kept


class MjpegCamera:
    """Serves ``http://127.0.0.1:{port}/video.mjpg`` until :meth:`close`."""

    def __init__(self, width: int = 320, height: int = 240, fps: float = 30.0) -> None:
        self.width, self.height, self.fps = width, height, fps
        self._away_until = 0.0
        self._lock = threading.Lock()
        self._sent: OrderedDict[int, float] = OrderedDict()  # frame number → [s, Unix] sent
        self._codec = av.CodecContext.create("mjpeg", "w")
        self._codec.width, self._codec.height, self._codec.pix_fmt = width, height, "yuvj420p"
        self._codec.time_base = fractions.Fraction(1, round(fps))
        self._codec.options = {"qmin": "2", "qmax": "4"}  # sharp bars
        self._codec.open()
        camera = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # http.server's name
                if camera.away:
                    self.send_error(503, "camera rebooting")
                    return
                self.send_response(200)
                self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                self.end_headers()
                number, start = 0, time.monotonic()
                try:
                    while not camera.away:
                        data = camera._jpeg(number)
                        delay = start + number / camera.fps - time.monotonic()
                        if delay > 0:
                            time.sleep(delay)
                        camera._note_sent(number)
                        self.wfile.write(
                            b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % len(data)
                            + data
                            + b"\r\n"
                        )
                        number += 1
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

    def sent_at_ms(self, number: int) -> float | None:
        """[ms, Unix] when frame ``number`` of the latest viewer was sent (None: not kept)."""
        with self._lock:
            sent = self._sent.get(number)
        return sent * 1000.0 if sent is not None else None

    def close(self) -> None:
        """Stop serving."""
        self._server.shutdown()
        self._server.server_close()

    def _note_sent(self, number: int) -> None:
        with self._lock:
            self._sent[number] = time.time()
            while len(self._sent) > SENT_KEPT:
                self._sent.popitem(last=False)

    def _jpeg(self, number: int) -> bytes:
        bits = (number >> np.arange(BARS)) & 1
        row = np.repeat(np.where(bits, 235, 16).astype(np.uint8), -(-self.width // BARS))[: self.width]
        picture = np.repeat(np.repeat(row[None, :, None], self.height, axis=0), 3, axis=2)
        frame = av.VideoFrame.from_ndarray(picture, format="rgb24").reformat(format="yuvj420p")
        with self._lock:
            return b"".join(bytes(packet) for packet in self._codec.encode(frame))
