"""The MES gateway: a REST API over the cell's bus, with jobs persisted in a database."""
