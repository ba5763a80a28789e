"""People as policies: each person policy has the interface of the simulated agent it sits beside."""

import numpy as np

from lad.agents.assistant import Assistant, NoAssistant, SimulatedAssistant, repeated_rows
from lad.agents.help_policy import HelpPolicy, HelpSource
from lad.agents.observation import NOBODY, AssistantObservation, Hands, RobotObservation
from lad.agents.person import PersonAssistant, PersonDriver, PersonHelp

B = 3


def _observation(hands=NOBODY):
    robot = RobotObservation(0.0, np.zeros((B, 3)), np.zeros((B, 2)), np.full((B, 720), np.inf), np.zeros(B, bool))
    driver = np.array([[0.5, 0.1], [0.5, 0.2], [0.5, 0.3]])
    intended = np.array([[0.9, -0.1], [0.9, -0.2], [0.9, -0.3]])
    return AssistantObservation(robot, driver, intended, np.ones(B, bool), hands)


class _Counting(SimulatedAssistant):
    """The simulated assistant, counting the ticks it is asked (its memory stays current)."""

    def __init__(self):
        self.asked = 0

    def command(self, observation):
        self.asked += 1
        return super().command(observation)


def test_a_person_at_the_assistants_seat_is_an_assistant():
    assert isinstance(PersonAssistant(), Assistant)
    assert isinstance(PersonHelp(HelpPolicy(kind="never")), HelpSource)
    assert isinstance(HelpPolicy(kind="never"), HelpSource)


def test_the_persons_stick_where_they_give_one_and_the_assistant_besides_elsewhere():
    beside = _Counting()
    person = PersonAssistant(beside)
    hands = Hands(assistant=np.array([False, True, False]), assistant_stick=np.array([[0, 0], [0.2, 0.7], [0, 0]]))
    seen = _observation(hands)
    np.testing.assert_array_equal(person.command(seen), [[0.9, -0.1], [0.2, 0.7], [0.9, -0.3]])
    np.testing.assert_array_equal(person.act(seen), [-0.1, 0.7, -0.3])
    assert beside.asked == 2  # asked every tick, whoever leads
    np.testing.assert_array_equal(person.command(_observation()), _observation().intended)


def test_a_person_alone_at_the_assistants_seat_passes_the_drivers_stick_where_they_give_none():
    person = PersonAssistant()
    hands = Hands(assistant=np.array([True, False, False]), assistant_stick=np.array([[0.1, -0.9], [0, 0], [0, 0]]))
    seen = _observation(hands)
    np.testing.assert_array_equal(person.command(seen), [[0.1, -0.9], [0.5, 0.2], [0.5, 0.3]])
    # The rows where the driver's own stick passes are the driver's, whatever the arbitration says.
    np.testing.assert_array_equal(repeated_rows(person, seen), [False, True, True])
    assert repeated_rows(PersonAssistant(SimulatedAssistant()), seen) is None
    np.testing.assert_array_equal(repeated_rows(NoAssistant(), seen), [True, True, True])


def test_the_help_button_under_a_persons_hand():
    button = PersonHelp(HelpPolicy(kind="always"))
    held = np.full(B, -np.inf)
    pressed, _ = button.request(np.zeros(B), None, held, 0.0, NOBODY)
    np.testing.assert_array_equal(pressed, [True, True, True])
    hands = Hands(help=np.array([True, False, False]), help_pressed=np.zeros(B, bool))
    np.testing.assert_array_equal(button.request(np.zeros(B), None, held, 0.0, hands)[0], [False, True, True])
    never = PersonHelp(HelpPolicy(kind="never"))
    takeover = Hands(takeover=np.array([False, True, False]), off=np.array([False, True, True]))
    np.testing.assert_array_equal(never.request(np.zeros(B), None, held, 0.0, takeover)[0], [False, False, False])
    takeover = Hands(takeover=np.array([False, True, False]))
    np.testing.assert_array_equal(never.request(np.zeros(B), None, held, 0.0, takeover)[0], [False, True, False])
    assert not never.uses_obstacle_distance and PersonHelp(HelpPolicy(kind="threshold")).uses_obstacle_distance


def test_a_person_on_the_drivers_stick():
    planned = np.array([[1.0, 0.1], [1.0, 0.2], [1.0, 0.3]])
    hands = Hands(driver=np.array([False, False, True]), driver_stick=np.array([[0, 0], [0, 0], [-0.4, 0.5]]))
    driver = PersonDriver()
    np.testing.assert_array_equal(driver.intend(planned, hands), [[1.0, 0.1], [1.0, 0.2], [-0.4, 0.5]])
    assert driver.intend(planned, NOBODY) is planned
    np.testing.assert_array_equal(driver.simulated(np.ones(B, bool), hands), [True, True, False])
