"""The knowledge base as read-only web pages: datasette with ontogeny's plugin (``ontogeny serve``)."""

from ontogeny.serve.app import DATABASE, LOOPBACK, ServeError, build, serve, sqlite_path

__all__ = ["DATABASE", "LOOPBACK", "ServeError", "build", "serve", "sqlite_path"]
