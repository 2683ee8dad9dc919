"""``paper``: every reproduction of the paper's simulations, one after the other."""

from workbench.paper.reproduction import PaperSuite

STUDY = PaperSuite(
    name="paper",
    description="every simulation of the paper, each claim beside our measurement",
    studies=(
        "paper-toy",
        "paper-fig7",
        "paper-fig9",
        "paper-fig10",
        "paper-fig11-12",
        "paper-fig13",
        "paper-fig14-15",
        "paper-fig16-17",
        "paper-fig18",
        "paper-fig19",
        "paper-interference",
    ),
)
