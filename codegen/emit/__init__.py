"""Spec -> generated/<robot>/: CasADi C of the stage Functions, OSQP workspaces, config, manifest."""
