(define (domain corridors-domain)
 (:requirements :strips :typing :negative-preconditions :action-costs)
 (:types robot place corridor)
 (:predicates 
             (at ?r - robot ?p - place)
             (enter_from ?c - corridor ?p - place)
             (leave_to ?c - corridor ?p - place)
             (visited ?p - place)
 )
 (:functions 
             (crossing_cost ?c - corridor ?f - place)
             (total-cost)
 )
 (:action cross
  :parameters ( ?r - robot ?c - corridor ?from - place ?to - place)
  :precondition (and (at ?r ?from) (enter_from ?c ?from) (leave_to ?c ?to) (not (visited ?to)))
  :effect (and (at ?r ?to) (not (at ?r ?from)) (visited ?to) (increase (total-cost) (crossing_cost ?c ?from))))
)
