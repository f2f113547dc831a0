"""ABB controllers behind :class:`services.robot_adapter.driver.RobotDriver`: Robot Web Services
(``rws*``) for readings and joint-target moves through the shipped RAPID server module."""
