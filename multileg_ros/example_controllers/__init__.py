"""Example controllers (:class:`multileg_ros.core.controllers.Controller` subclasses), each with
its compiled form: ``head_speed:HeadSpeedPI`` and ``phase_feedback:PhaseFeedbackGait``."""
