from services.scanner_adapter.main import main

main()
