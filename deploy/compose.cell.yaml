# One cell of several on a shared Zenoh router (deploy/README.md, "Several cells against one
# router"), laid over compose.yaml: the router is not started here, and every service logs in as
# <cell>.<role> (deploy/router_cells.py), so it can reach its own cell's keys only.
#   ./make-secrets.sh "$CELL"      # passwords; append secrets/zenoh-users.txt to the router's
#   docker compose -f compose.yaml -f compose.cell.yaml up -d
# .env sets GRINDCELL_CELL_ID (the <cell> of the usernames) and GRINDCELL_CONNECT (the shared
# router, e.g. ["tcp/cells-router.example:7447"]). Needs Docker Compose 2.24.4 or later (!reset,
# !override). Not run here: these machines cannot start containers.

services:
  router:
    profiles: ["own-router"] # the cells share a router elsewhere: not started

  robot_adapter:
    depends_on: !reset []
    environment:
      GRINDCELL_USERNAME: ${GRINDCELL_CELL_ID:?set GRINDCELL_CELL_ID in .env}.robot_adapter

  scanner_adapter:
    depends_on: !reset []
    environment:
      GRINDCELL_USERNAME: ${GRINDCELL_CELL_ID:?set GRINDCELL_CELL_ID in .env}.scanner_adapter

  calibration_solver:
    depends_on: !reset []
    environment:
      GRINDCELL_USERNAME: ${GRINDCELL_CELL_ID:?set GRINDCELL_CELL_ID in .env}.calibration_solver

  path_transformer:
    depends_on: !reset []
    environment:
      GRINDCELL_USERNAME: ${GRINDCELL_CELL_ID:?set GRINDCELL_CELL_ID in .env}.path_transformer

  gateway:
    depends_on: !override
      calibration_solver:
        condition: service_healthy
    environment:
      GRINDCELL_USERNAME: ${GRINDCELL_CELL_ID:?set GRINDCELL_CELL_ID in .env}.gateway
