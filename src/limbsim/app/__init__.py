"""The browser app: its JSON API, payloads and the plain HTML/JS page."""
