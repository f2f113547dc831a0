from services.robot_adapter.main import main

main()
