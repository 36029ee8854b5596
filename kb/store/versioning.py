"""Schema versioning: create the schema in an empty database, refuse one of another version."""

from __future__ import annotations

from datetime import UTC, datetime

from sqlalchemy import Connection, insert, inspect, select
from sqlalchemy.exc import SQLAlchemyError

from kb.errors import KnowledgeBaseError, SchemaVersionError
from kb.schema import SCHEMA_VERSION, Base, Meta, view_ddl
from kb.store.engines import Engines, _one_line, _refuse_foreign


class Versioning(Engines):
    """Creating the schema and checking its version."""

    def _prepare(self, create: bool) -> None:
        try:
            # Look first under a read lock only: opening must not stall a writer at work.
            with self._engine.connect() as conn, conn.begin():
                version = self._version(conn)
            if version is None:
                if not create:
                    raise KnowledgeBaseError(
                        f"no knowledge base at {self.url} (the database is empty)"
                    )
                with self._write() as conn:
                    version = self._version(conn)  # another process may have been quicker
                    if version is None:
                        Base.metadata.create_all(conn)
                        for ddl in view_ddl(conn.dialect.name).values():
                            conn.exec_driver_sql(ddl)
                        conn.execute(
                            insert(Meta.__table__),
                            [
                                {"key": "schema_version", "value": str(SCHEMA_VERSION)},
                                {"key": "created", "value": datetime.now(UTC).isoformat()},
                            ],
                        )
                        version = str(SCHEMA_VERSION)
        except SQLAlchemyError as error:
            raise KnowledgeBaseError(
                f"cannot open the knowledge base at {self.url}: {_one_line(error)}"
            ) from None
        if version != str(SCHEMA_VERSION):
            raise SchemaVersionError(
                f"the knowledge base at {self.url} has schema version {version}, this program reads "
                f"version {SCHEMA_VERSION}; it is never migrated silently: open another file or "
                f"rebuild it with this version"
            )

    def _version(self, conn: Connection) -> str | None:
        """The recorded schema version; None for an empty database; an error for a foreign one."""
        names = set(inspect(conn).get_table_names())
        if "meta" in names:
            found = conn.scalar(select(Meta.value).where(Meta.key == "schema_version"))
            return "(none)" if found is None else found
        _refuse_foreign(names, self.url)
        return None

    @property
    def schema_version(self) -> int:
        """The schema version recorded in the knowledge base."""
        with self._engine.connect() as conn:
            return int(conn.scalar(select(Meta.value).where(Meta.key == "schema_version")) or 0)
