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
             (crossing_cost ?c - corridor)
             (total-cost)
 )
 (:action cross
  :parameters ( ?r - robot ?c - corridor ?frm - place ?to - place)
  :precondition (and (at ?r ?frm) (enter_from ?c ?frm) (leave_to ?c ?to) (not (visited ?to)))
  :effect (and (at ?r ?to) (not (at ?r ?frm)) (visited ?to) (increase (total-cost) (crossing_cost ?c))))
)
