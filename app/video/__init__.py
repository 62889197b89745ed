"""The camera platform's live video: its source, and WebRTC to the consoles."""
