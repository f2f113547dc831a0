"""The MES gateway process."""

from services.gateway.main import main

main()
