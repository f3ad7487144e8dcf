# pom_eval (being written)
