# grindcell on one cell PC: the Zenoh router (access control, username/password), the four
# services as Zenoh clients, and the MES gateway. Start order follows health: the router, then
# the services, then the gateway once the calibration solver is up.
#   cd deploy && cp .env.example .env && ./make-secrets.sh && docker compose up -d
# Configuration: .env (every GRINDCELL_ variable, see .env.example) and secret files in secrets/.
name: grindcell

x-service: &service
  image: ${GRINDCELL_IMAGE:-localhost/grindcell:0.1.0}
  env_file: .env
  restart: unless-stopped
  stop_grace_period: 10s
  volumes:
    - grindcell-data:/var/lib/grindcell
  depends_on:
    router:
      condition: service_healthy

services:
  router:
    # The same 1.x minor as the eclipse-zenoh wheel (tests/deploy checks it).
    image: docker.io/eclipse/zenoh:1.10.2
    command: ["-c", "/etc/zenoh/router.json5"]
    restart: unless-stopped
    ports:
      - "7447:7447"
    configs:
      - source: router_config
        target: /etc/zenoh/router.json5
    secrets:
      - source: zenoh_users
        target: zenoh-users.txt
    healthcheck:
      test: ["CMD-SHELL", "nc -z 127.0.0.1 7447"]
      interval: 5s
      timeout: 3s
      retries: 12

  robot_adapter:
    <<: *service
    command: ["grindcell-robot_adapter"]
    environment:
      GRINDCELL_USERNAME: robot_adapter
    secrets:
      - source: robot_adapter_password
        target: grindcell_password

  scanner_adapter:
    <<: *service
    command: ["grindcell-scanner_adapter"]
    environment:
      GRINDCELL_USERNAME: scanner_adapter
    secrets:
      - source: scanner_adapter_password
        target: grindcell_password

  calibration_solver:
    <<: *service
    command: ["grindcell-calibration_solver"]
    environment:
      GRINDCELL_USERNAME: calibration_solver
    secrets:
      - source: calibration_solver_password
        target: grindcell_password

  path_transformer:
    <<: *service
    command: ["grindcell-path_transformer"]
    environment:
      GRINDCELL_USERNAME: path_transformer
    secrets:
      - source: path_transformer_password
        target: grindcell_password

  gateway:
    <<: *service
    command: ["grindcell-gateway"]
    environment:
      GRINDCELL_USERNAME: gateway
      # HTTPS with the certificate of ./make-secrets.sh (the gateway refuses plain HTTP off loopback).
      GRINDCELL_GATEWAY_TLS_CERTIFICATE: /run/secrets/gateway-tls.crt
      GRINDCELL_GATEWAY_TLS_PRIVATE_KEY: /run/secrets/gateway-tls.key
    ports:
      - "${GRINDCELL_HTTP_PORT:-8080}:8080"
    depends_on:
      router:
        condition: service_healthy
      calibration_solver:
        condition: service_healthy
    secrets:
      - source: gateway_password
        target: grindcell_password
      - source: gateway_bootstrap_key
        target: grindcell_gateway_bootstrap_key
      - source: gateway_tls_certificate
        target: gateway-tls.crt
      - source: gateway_tls_private_key
        target: gateway-tls.key

volumes:
  grindcell-data:

configs:
  router_config:
    file: ./zenoh-router.json5

# Made by ./make-secrets.sh (never committed: secrets/ is ignored).
secrets:
  zenoh_users:
    file: ./secrets/zenoh-users.txt
  robot_adapter_password:
    file: ./secrets/robot_adapter.password
  scanner_adapter_password:
    file: ./secrets/scanner_adapter.password
  calibration_solver_password:
    file: ./secrets/calibration_solver.password
  path_transformer_password:
    file: ./secrets/path_transformer.password
  gateway_password:
    file: ./secrets/gateway.password
  gateway_bootstrap_key:
    file: ./secrets/gateway_bootstrap_key
  gateway_tls_certificate:
    file: ./secrets/gateway-tls.crt
  gateway_tls_private_key:
    file: ./secrets/gateway-tls.key
