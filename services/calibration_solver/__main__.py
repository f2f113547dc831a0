from services.calibration_solver.main import main

main()
